// A joinable thread with an explicit stack size and a name.
//
// std::thread cannot set a stack size: it gets the process default
// (RLIMIT_STACK, 8 MiB on Debian), and under mlockall(MCL_CURRENT |
// MCL_FUTURE) without MCL_ONFAULT all of it is resident from the start. The
// helper threads (recorder, checkpoint writer) need a few KiB, so they are
// made with pthread_create and a sized attribute. Joined by join() or the
// destructor.
#pragma once

#include <pthread.h>

#include <cstddef>
#include <string>

namespace qfusion::linux_backend {

class SizedThread {
 public:
  SizedThread() = default;
  ~SizedThread() { join(); }
  SizedThread(const SizedThread&) = delete;
  SizedThread& operator=(const SizedThread&) = delete;

  // Starts fn(arg) on a thread with a stack of stack_bytes (rounded up to
  // the page size; at least PTHREAD_STACK_MIN) named name (at most 15
  // characters, the kernel's limit). False with a message in error.
  bool start(std::size_t stack_bytes, const char* name, void (*fn)(void*), void* arg, std::string& error);
  void join();
  bool joinable() const { return running_; }

  // The stack size the thread was given (after rounding), 0 before start.
  std::size_t stack_bytes() const { return stack_bytes_; }

 private:
  pthread_t th_{};
  bool running_ = false;
  std::size_t stack_bytes_ = 0;
};

// The stack size a SizedThread gets for a request: page-rounded, at least
// the platform minimum.
std::size_t thread_stack_size(std::size_t requested);

}  // namespace qfusion::linux_backend
