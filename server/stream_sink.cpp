#include "server/stream_sink.h"

#include <algorithm>
#include <utility>

namespace shiptwin::server {

void StreamSink::Ring::PushBack(StreamItem&& item, uint64_t n) {
  const size_t pos = (head + count) % items.size();
  items[pos] = std::move(item);
  order[pos] = n;
  ++count;
}

void StreamSink::Ring::PopFront() {
  items[head] = StreamItem{};  // releases the shared frame now
  head = (head + 1) % items.size();
  --count;
}

void StreamSink::Ring::Grow(size_t capacity) {
  if (capacity <= items.size()) return;
  Ring bigger(capacity);
  while (count) {
    bigger.PushBack(std::move(Front()), FrontOrder());
    PopFront();
  }
  *this = std::move(bigger);
}

StreamSink::StreamSink(std::atomic<uint64_t>* global_drops, api::StreamFormat format)
    : global_drops_(global_drops), format_(format) {}

void StreamSink::SetWaker(std::function<void()> waker) {
  std::lock_guard<std::mutex> lock(mutex_);
  waker_ = std::move(waker);
}

void StreamSink::SetCapacity(size_t telemetry, size_t control) {
  std::lock_guard<std::mutex> lock(mutex_);
  telemetry_.Grow(telemetry);
  control_.Grow(control);
}

void StreamSink::CountDrop() {
  dropped_.fetch_add(1, std::memory_order_relaxed);
  if (global_drops_) global_drops_->fetch_add(1, std::memory_order_relaxed);
}

bool StreamSink::TakeWakeLocked() {
  if (!idle_ || detached_ || !waker_) return false;
  idle_ = false;
  return true;
}

// The waker is set before the sink is shared and never reassigned, so calling it outside the
// lock is safe; Detach() only stops new wakes.
void StreamSink::PushTelemetry(SharedText frame, uint64_t twin_uid, uint64_t seq) {
  bool wake = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closing_ || detached_) return;
    if (telemetry_.full()) {
      telemetry_.PopFront();  // newest telemetry wins
      CountDrop();
    }
    StreamItem item;
    item.kind = StreamItem::Kind::kTelemetry;
    item.text = std::move(frame);
    item.twin_uid = twin_uid;
    item.seq = seq;
    telemetry_.PushBack(std::move(item), next_order_++);
    wake = TakeWakeLocked();
  }
  if (wake) waker_();
}

void StreamSink::PushControlItem(StreamItem&& item) {
  bool wake = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closing_ || detached_) return;
    if (control_.full()) {
      control_.PopFront();
      CountDrop();
    }
    control_.PushBack(std::move(item), next_order_++);
    wake = TakeWakeLocked();
  }
  if (wake) waker_();
}

void StreamSink::PushControl(SharedText message) {
  StreamItem item;
  item.kind = StreamItem::Kind::kControl;
  item.text = std::move(message);
  PushControlItem(std::move(item));
}

void StreamSink::PushReplayMarker(uint64_t twin_uid) {
  StreamItem item;
  item.kind = StreamItem::Kind::kReplay;
  item.twin_uid = twin_uid;
  PushControlItem(std::move(item));
}

void StreamSink::PushClose(uint16_t code, bool discard_telemetry) {
  bool wake = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closing_ || detached_) return;
    closing_ = true;
    close_code_ = code;
    if (discard_telemetry) {
      while (telemetry_.count) telemetry_.PopFront();
    }
    wake = TakeWakeLocked();
  }
  if (wake) waker_();
}

void StreamSink::DiscardTelemetry(uint64_t twin_uid, uint64_t up_to_seq) {
  std::lock_guard<std::mutex> lock(mutex_);
  Ring kept(telemetry_.capacity());
  while (telemetry_.count) {
    StreamItem& item = telemetry_.Front();
    const uint64_t n = telemetry_.FrontOrder();
    if (!(item.twin_uid == twin_uid && item.seq <= up_to_seq)) kept.PushBack(std::move(item), n);
    telemetry_.PopFront();
  }
  telemetry_ = std::move(kept);
}

bool StreamSink::Pop(StreamItem& out) {
  std::lock_guard<std::mutex> lock(mutex_);
  Ring* from = nullptr;
  if (telemetry_.count && control_.count) {
    from = telemetry_.FrontOrder() < control_.FrontOrder() ? &telemetry_ : &control_;
  } else if (telemetry_.count) {
    from = &telemetry_;
  } else if (control_.count) {
    from = &control_;
  }
  if (from) {
    out = std::move(from->Front());
    from->PopFront();
    return true;
  }
  if (closing_ && !close_sent_) {
    close_sent_ = true;
    out = StreamItem{};
    out.kind = StreamItem::Kind::kClose;
    out.close_code = close_code_;
    return true;
  }
  idle_ = true;
  return false;
}

void StreamSink::Detach() {
  std::lock_guard<std::mutex> lock(mutex_);
  detached_ = true;
  while (telemetry_.count) telemetry_.PopFront();
  while (control_.count) control_.PopFront();
}

bool StreamSink::closing() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return closing_;
}

size_t StreamSink::queued() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return telemetry_.count + control_.count;
}

}  // namespace shiptwin::server
