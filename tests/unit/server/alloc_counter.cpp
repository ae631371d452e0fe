// Global operator new replacement that counts allocations made by a watched thread while
// counting is on (wake_test.cpp).
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <new>

std::atomic<bool> g_counting{false};
std::atomic<uint64_t> g_allocations{0};
thread_local bool t_watched = false;

void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed) && t_watched) g_allocations.fetch_add(1);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
