#include "server/server_state.h"

namespace shiptwin::server {

uint64_t ConnectionTracker::Add(std::weak_ptr<Closable> connection) {
  uint64_t id = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    id = next_id_++;
    connections_.emplace(id, connection);
  }
  if (shutting_down_.load()) {
    if (auto c = connection.lock()) c->Shutdown();
  }
  return id;
}

void ConnectionTracker::Remove(uint64_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  connections_.erase(id);
}

void ConnectionTracker::ShutdownAll() {
  shutting_down_.store(true);
  std::vector<std::shared_ptr<Closable>> live;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [id, weak] : connections_) {
      if (auto c = weak.lock()) live.push_back(std::move(c));
    }
  }
  for (auto& c : live) c->Shutdown();
}

size_t ConnectionTracker::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return connections_.size();
}

}  // namespace shiptwin::server
