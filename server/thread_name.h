// Names the calling thread for top -H, ps -L, gdb and perf ("sim-0", "io-1", "snapshot"; Linux
// keeps 15 bytes). The process's main thread keeps the executable's name, which pgrep and
// container tooling match on.
#pragma once

#include <pthread.h>

#include <string>

namespace shiptwin::server {

inline void NameThisThread(const std::string& name) {
  pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
}

}  // namespace shiptwin::server
