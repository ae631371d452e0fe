// A value kept on the heap only once something writes it: get() of an empty box is a shared
// default-constructed T, so a struct can carry a large member most of its instances never use
// (a simulated twin's estimator state) at the cost of one pointer. Copies copy the value.
// A box declares no fields of its own: a codec unwraps it (kIsLazyBox) and treats the T it holds
// as it would the member itself, so the wire form does not change (an encoder writes the
// default when empty, a decoder materialises it).
#pragma once

#include <memory>

namespace shiptwin::core {

template <class T>
class LazyBox {
 public:
  LazyBox() = default;
  LazyBox(const LazyBox& o) : p_(o.p_ ? std::make_unique<T>(*o.p_) : nullptr) {}
  LazyBox(LazyBox&&) noexcept = default;
  LazyBox& operator=(const LazyBox& o) {
    if (this != &o) p_ = o.p_ ? std::make_unique<T>(*o.p_) : nullptr;
    return *this;
  }
  LazyBox& operator=(LazyBox&&) noexcept = default;

  const T& get() const { return p_ ? *p_ : Default(); }
  const T* operator->() const { return &get(); }
  operator const T&() const { return get(); }  // NOLINT: reads bind as a T
  // The value to write, allocated (a default T) on first use.
  T& mut() {
    if (!p_) p_ = std::make_unique<T>();
    return *p_;
  }
  bool allocated() const { return p_ != nullptr; }
  void reset() { p_.reset(); }

 private:
  static const T& Default() {
    static const T value{};
    return value;
  }
  std::unique_ptr<T> p_;
};

template <class T>
inline constexpr bool kIsLazyBox = false;
template <class T>
inline constexpr bool kIsLazyBox<LazyBox<T>> = true;

}  // namespace shiptwin::core
