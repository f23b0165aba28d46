// libqfusion_hil_alloc_count.so: an LD_PRELOAD allocation counter for the HIL
// tests (the "no allocation in the loop" claim of docs/linux-backend.md).
//
// Every allocation entry point of the C library is interposed and counted per
// thread, then forwarded to glibc's own allocator (__libc_*), so free() needs
// no wrapper: malloc, calloc, realloc, reallocarray, posix_memalign,
// aligned_alloc, memalign, valloc, pvalloc. operator new / new[] (also the
// aligned and nothrow forms) reach them through libstdc++, which calls
// malloc / aligned_alloc through the PLT; qfusion-hil-alloc-probe checks that
// each of these is seen.
//
// SIGUSR1 appends a snapshot to $QFUSION_ALLOC_COUNT_FILE:
//   snapshot N
//   thread TID COMM COUNT      (one line per thread that ever allocated)
//   end
// The handler uses only async-signal-safe calls (open, read, write, close)
// and allocates nothing. A test takes one snapshot after warm-up and one at
// the end of the steady state; the difference per thread is what the threads
// allocated in between.
#include <fcntl.h>
#include <signal.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

extern "C" {
void* __libc_malloc(std::size_t n);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t n);
void* __libc_memalign(std::size_t align, std::size_t n);
void* __libc_valloc(std::size_t n);
void* __libc_pvalloc(std::size_t n);
}

namespace {

constexpr int kSlots = 64;  // threads that ever allocated (more: counted in the last slot)

struct Slot {
  std::atomic<long> tid{0};
  std::atomic<std::uint64_t> count{0};
};

Slot g_slots[kSlots];
std::atomic<int> g_used{0};
std::atomic<std::uint64_t> g_snapshots{0};
char g_path[512] = {};

thread_local Slot* t_slot __attribute__((tls_model("initial-exec"))) = nullptr;

void count() {
  Slot* s = t_slot;
  if (s == nullptr) {
    int i = g_used.fetch_add(1, std::memory_order_relaxed);
    if (i >= kSlots) i = kSlots - 1;
    s = &g_slots[i];
    s->tid.store(static_cast<long>(::syscall(SYS_gettid)), std::memory_order_relaxed);
    t_slot = s;
  }
  s->count.fetch_add(1, std::memory_order_relaxed);
}

// ---- async-signal-safe snapshot ------------------------------------------
struct Out {
  char buf[256];
  std::size_t n = 0;
  void str(const char* s) {
    while (*s != '\0' && n < sizeof buf) buf[n++] = *s++;
  }
  void num(std::uint64_t v) {
    char d[24];
    int k = 0;
    do {
      d[k++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0);
    while (k > 0 && n < sizeof buf) buf[n++] = d[--k];
  }
  void flush(int fd) {
    std::size_t off = 0;
    while (off < n) {
      const ssize_t w = ::write(fd, buf + off, n - off);
      if (w <= 0) break;
      off += static_cast<std::size_t>(w);
    }
    n = 0;
  }
};

// The thread's name (/proc/self/task/TID/comm) into out, or "?".
void thread_name(long tid, Out& o) {
  Out p;
  p.str("/proc/self/task/");
  p.num(static_cast<std::uint64_t>(tid));
  p.str("/comm");
  p.buf[p.n < sizeof p.buf ? p.n : sizeof p.buf - 1] = '\0';
  char name[32] = {};
  const int fd = ::open(p.buf, O_RDONLY | O_CLOEXEC);
  ssize_t r = -1;
  if (fd >= 0) {
    r = ::read(fd, name, sizeof name - 1);
    ::close(fd);
  }
  if (r <= 0) {
    o.str("?");
    return;
  }
  for (ssize_t i = 0; i < r; ++i)
    if (name[i] == '\n' || name[i] == ' ') name[i] = i + 1 == r ? '\0' : '_';
  o.str(name);
}

void on_snapshot(int) {
  const int saved = errno;
  const int fd = ::open(g_path, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd >= 0) {
    Out o;
    o.str("snapshot ");
    o.num(g_snapshots.fetch_add(1) + 1);
    o.str("\n");
    o.flush(fd);
    int used = g_used.load();
    if (used > kSlots) used = kSlots;
    for (int i = 0; i < used; ++i) {
      const long tid = g_slots[i].tid.load();
      if (tid == 0) continue;  // slot taken, tid not stored yet: no count either
      o.str("thread ");
      o.num(static_cast<std::uint64_t>(tid));
      o.str(" ");
      thread_name(tid, o);
      o.str(" ");
      o.num(g_slots[i].count.load());
      o.str("\n");
      o.flush(fd);
    }
    o.str("end\n");
    o.flush(fd);
    ::close(fd);
  }
  errno = saved;
}

__attribute__((constructor)) void install() {
  const char* p = std::getenv("QFUSION_ALLOC_COUNT_FILE");
  if (p == nullptr || std::strlen(p) >= sizeof g_path) return;  // counting only, no snapshots
  std::memcpy(g_path, p, std::strlen(p) + 1);
  struct sigaction sa {};
  sa.sa_handler = on_snapshot;
  sa.sa_flags = SA_RESTART;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGUSR1, &sa, nullptr);
}

bool valid_alignment(std::size_t a) { return a != 0 && (a & (a - 1)) == 0 && a % sizeof(void*) == 0; }

}  // namespace

extern "C" {

// For qfusion-hil-alloc-probe (found with dlsym): this thread's count.
__attribute__((visibility("default"))) std::uint64_t qfusion_alloc_count_this_thread() {
  return t_slot == nullptr ? 0 : t_slot->count.load(std::memory_order_relaxed);
}

__attribute__((visibility("default"))) void* malloc(std::size_t n) noexcept {
  count();
  return __libc_malloc(n);
}
__attribute__((visibility("default"))) void* calloc(std::size_t n, std::size_t size) noexcept {
  count();
  return __libc_calloc(n, size);
}
__attribute__((visibility("default"))) void* realloc(void* p, std::size_t n) noexcept {
  count();
  return __libc_realloc(p, n);
}
__attribute__((visibility("default"))) void* reallocarray(void* p, std::size_t n, std::size_t size) noexcept {
  count();
  if (size != 0 && n > SIZE_MAX / size) {
    errno = ENOMEM;
    return nullptr;
  }
  return __libc_realloc(p, n * size);
}
__attribute__((visibility("default"))) int posix_memalign(void** out, std::size_t align, std::size_t n) noexcept {
  count();
  if (!valid_alignment(align)) return EINVAL;
  void* p = __libc_memalign(align, n);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
__attribute__((visibility("default"))) void* aligned_alloc(std::size_t align, std::size_t n) noexcept {
  count();
  return __libc_memalign(align, n);  // glibc's aligned_alloc is memalign
}
__attribute__((visibility("default"))) void* memalign(std::size_t align, std::size_t n) noexcept {
  count();
  return __libc_memalign(align, n);
}
__attribute__((visibility("default"))) void* valloc(std::size_t n) noexcept {
  count();
  return __libc_valloc(n);
}
__attribute__((visibility("default"))) void* pvalloc(std::size_t n) noexcept {
  count();
  return __libc_pvalloc(n);
}

}  // extern "C"
