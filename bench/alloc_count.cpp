// An allocation counter for the benchmark suite, loaded into a server with LD_PRELOAD (never
// linked into it): every malloc, calloc, realloc and aligned allocation (operator new calls
// malloc) adds one to a 64-bit counter in the file named by SHIPTWIN_ALLOC_COUNT_FILE, which
// the suite maps and reads twice around a window (bench/suite.py, docs/performance.md). Frees
// are not counted. The allocations themselves are glibc's (__libc_*), so nothing else changes;
// the cost is one relaxed atomic add on a shared cache line per allocation.
#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

extern "C" {
void* __libc_malloc(size_t n);
void* __libc_calloc(size_t n, size_t size);
void* __libc_realloc(void* p, size_t n);
void* __libc_memalign(size_t alignment, size_t n);
}

namespace {
uint64_t fallback_count;  // until the file is mapped, or without one
uint64_t* count = &fallback_count;

void counted() { __atomic_fetch_add(count, 1, __ATOMIC_RELAXED); }

__attribute__((constructor)) void MapCountFile() {
  const char* path = getenv("SHIPTWIN_ALLOC_COUNT_FILE");
  if (!path || !*path) return;
  int fd = open(path, O_RDWR | O_CREAT, 0600);
  if (fd < 0) return;
  if (ftruncate(fd, 4096) == 0) {
    void* p = mmap(nullptr, 4096, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    if (p != MAP_FAILED) {
      auto* mapped = static_cast<uint64_t*>(p);
      __atomic_store_n(mapped, __atomic_load_n(&fallback_count, __ATOMIC_RELAXED),
                       __ATOMIC_RELAXED);
      count = mapped;
    }
  }
  close(fd);
}
}  // namespace

// glibc declares these noexcept in C++ (__THROW).
extern "C" {
void* malloc(size_t n) noexcept {
  counted();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t size) noexcept {
  counted();
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t n) noexcept {
  counted();
  return __libc_realloc(p, n);
}
void* memalign(size_t alignment, size_t n) noexcept {
  counted();
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(size_t alignment, size_t n) noexcept {
  counted();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, size_t alignment, size_t n) noexcept {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return EINVAL;
  counted();
  void* p = __libc_memalign(alignment, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}  // extern "C"
