#include "qfusion/linux/sized_thread.hpp"

#include <limits.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>

namespace qfusion::linux_backend {

std::size_t thread_stack_size(std::size_t requested) {
  const long page_l = sysconf(_SC_PAGESIZE);
  const std::size_t page = page_l > 0 ? static_cast<std::size_t>(page_l) : 4096;
  const long min_l = sysconf(_SC_THREAD_STACK_MIN);  // glibc 2.34+: PTHREAD_STACK_MIN is not a constant
  const std::size_t min = min_l > 0 ? static_cast<std::size_t>(min_l) : 16384;
  std::size_t s = requested < min ? min : requested;
  return (s + page - 1) / page * page;
}

bool SizedThread::start(std::size_t stack_bytes, const char* name, void (*fn)(void*), void* arg,
                        std::string& error) {
  join();
  pthread_attr_t attr;
  int rc = pthread_attr_init(&attr);
  const std::size_t size = thread_stack_size(stack_bytes);
  if (rc == 0) rc = pthread_attr_setstacksize(&attr, size);
  struct Start {
    void (*fn)(void*);
    void* arg;
    char name[16];  // the kernel's limit, NUL included
  };
  // The trampoline's argument lives until the thread has read it: the thread
  // gets its own copy on the heap (start-up, not the real-time path).
  Start* s = nullptr;
  if (rc == 0) {
    s = new Start{fn, arg, {}};
    std::snprintf(s->name, sizeof s->name, "%s", name);
    rc = pthread_create(
        &th_, &attr,
        [](void* p) -> void* {
          const Start st = *static_cast<Start*>(p);
          delete static_cast<Start*>(p);
          // Named by itself before its work starts (per-thread views: top -H,
          // the HIL allocation count).
          pthread_setname_np(pthread_self(), st.name);
          st.fn(st.arg);
          return nullptr;
        },
        s);
    if (rc != 0) delete s;
  }
  pthread_attr_destroy(&attr);
  if (rc != 0) {
    error = std::string("pthread_create (") + name + ", stack " + std::to_string(size) + " bytes): " +
            std::strerror(rc);
    return false;
  }
  running_ = true;
  stack_bytes_ = size;
  return true;
}

void SizedThread::join() {
  if (!running_) return;
  pthread_join(th_, nullptr);
  running_ = false;
}

}  // namespace qfusion::linux_backend
