// One WebSocket connection's outgoing queue (docs/api.md "WebSocket"): bounded, never blocks a
// producer, and keeps a slow client from growing memory.
//
// Two bounded rings, one for telemetry frames and one for control messages (events, hello,
// error, pong, replay markers), each holding at most its capacity (kCapacity by default; a fleet
// stream raises it with the number of twins it follows, since all twins of a period publish at
// the same instant); every item carries an enqueue number so the consumer pops them in the order
// they were pushed. When the telemetry ring is full the
// oldest frame is dropped (newest telemetry wins); events are kept (a full control ring drops its
// oldest too, as a last resort). Drops are counted per connection and in a global counter.
// Frames are shared_ptr<const std::string> serialised once per twin and shared by every
// subscriber: pushing copies a pointer, it does not allocate. The sink's format (fixed at
// construction: the connection's negotiated subprotocol) says which serialisation its telemetry
// frames are: JSON text or the binary frame of api/telemetry_binary.h; everything else it holds
// is JSON text.
//
// The consumer (the session's strand) pops until the queue is empty, which marks it idle; the
// next push then calls the waker once (outside the lock) so the session starts writing again.
// At most one wake is outstanding at any time.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "api/telemetry_binary.h"

namespace shiptwin::server {

using SharedText = std::shared_ptr<const std::string>;

struct StreamItem {
  // kReplay marks where the session sends the replay it holds for twin_uid (resume, since_seq).
  enum class Kind : uint8_t { kNone, kTelemetry, kControl, kReplay, kClose };
  Kind kind = Kind::kNone;
  SharedText text;          // kTelemetry (in the sink's format) / kControl (JSON)
  uint64_t twin_uid = 0;    // kTelemetry / kReplay: the twin the item belongs to
  uint64_t seq = 0;         // kTelemetry
  uint16_t close_code = 0;  // kClose
};

class StreamSink {
 public:
  static constexpr size_t kCapacity = 64;

  // `global_drops` (may be null) is incremented for every dropped item. `format`: what its
  // telemetry frames are (producers pick the serialisation by it).
  explicit StreamSink(std::atomic<uint64_t>* global_drops = nullptr,
                      api::StreamFormat format = api::StreamFormat::kJson);

  api::StreamFormat format() const { return format_; }

  // Producers (simulation workers, REST handlers, the session itself). Never block on I/O.
  void PushTelemetry(SharedText frame, uint64_t twin_uid, uint64_t seq);
  void PushControl(SharedText message);
  void PushReplayMarker(uint64_t twin_uid);
  // Raises the ring capacities (never below what is queued); allocation happens here only.
  void SetCapacity(size_t telemetry, size_t control);
  // Ends the stream with a close frame of `code` after the queued items; with
  // `discard_telemetry`, queued telemetry is dropped first (shutdown). Later pushes are ignored.
  void PushClose(uint16_t code, bool discard_telemetry = false);
  // Removes queued frames of `twin_uid` with seq <= up_to_seq (they are being replayed).
  void DiscardTelemetry(uint64_t twin_uid, uint64_t up_to_seq);

  // Consumer. Returns false when nothing is queued and marks the sink idle (the next push
  // wakes the consumer).
  bool Pop(StreamItem& out);

  // The waker runs on the producer's thread, outside the sink's lock; it must not block.
  void SetWaker(std::function<void()> waker);
  // Stops waking (the connection is gone) and drops everything queued.
  void Detach();

  uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  bool closing() const;
  size_t queued() const;

 private:
  struct Ring {
    explicit Ring(size_t capacity) : items(capacity), order(capacity) {}
    std::vector<StreamItem> items;
    std::vector<uint64_t> order;
    size_t head = 0, count = 0;
    size_t capacity() const { return items.size(); }
    bool full() const { return count == items.size(); }
    void PushBack(StreamItem&& item, uint64_t n);
    void Grow(size_t capacity);
    void PopFront();
    StreamItem& Front() { return items[head]; }
    uint64_t FrontOrder() const { return order[head]; }
  };
  // Marks the sink busy; returns the waker to call (outside the lock) when it was idle.
  bool TakeWakeLocked();
  void CountDrop();
  void PushControlItem(StreamItem&& item);

  mutable std::mutex mutex_;
  Ring telemetry_{kCapacity};
  Ring control_{kCapacity};
  uint64_t next_order_ = 0;
  bool idle_ = true;
  bool closing_ = false;
  bool close_sent_ = false;
  bool detached_ = false;
  uint16_t close_code_ = 0;
  std::function<void()> waker_;
  std::atomic<uint64_t> dropped_{0};
  std::atomic<uint64_t>* global_drops_;
  const api::StreamFormat format_;
};

}  // namespace shiptwin::server
