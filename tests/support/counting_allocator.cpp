#include "counting_allocator.hpp"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#define QF_HAVE_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define QF_HAVE_ASAN 1
#endif
#endif

#if defined(__GLIBC__) && !defined(QF_HAVE_ASAN)
#define QF_COUNT_MALLOC 1
#endif

namespace {
std::atomic<std::uint64_t> g_news{0};
std::atomic<std::uint64_t> g_deletes{0};
std::atomic<std::uint64_t> g_mallocs{0};

void* do_new(std::size_t n) {
  g_news.fetch_add(1, std::memory_order_relaxed);
  if (n == 0) n = 1;
  void* p = std::malloc(n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

void* do_new_nothrow(std::size_t n) noexcept {
  g_news.fetch_add(1, std::memory_order_relaxed);
  if (n == 0) n = 1;
  return std::malloc(n);
}

void* do_new_aligned(std::size_t n, std::align_val_t al) noexcept {
  g_news.fetch_add(1, std::memory_order_relaxed);
  const auto a = static_cast<std::size_t>(al);
  std::size_t size = n == 0 ? a : (n + a - 1) / a * a;
  return std::aligned_alloc(a, size);
}

void do_delete(void* p) noexcept {
  if (p == nullptr) return;
  g_deletes.fetch_add(1, std::memory_order_relaxed);
  std::free(p);
}
}  // namespace

namespace qfusion::testsupport {
AllocCounts alloc_counts() {
  AllocCounts c;
  c.news = g_news.load(std::memory_order_relaxed);
  c.deletes = g_deletes.load(std::memory_order_relaxed);
  c.mallocs = g_mallocs.load(std::memory_order_relaxed);
  return c;
}
void reset_alloc_counts() {
  g_news.store(0, std::memory_order_relaxed);
  g_deletes.store(0, std::memory_order_relaxed);
  g_mallocs.store(0, std::memory_order_relaxed);
}
bool malloc_counted() {
#if defined(QF_COUNT_MALLOC)
  return true;
#else
  return false;
#endif
}
}  // namespace qfusion::testsupport

// ---- replaceable global allocation functions ----
void* operator new(std::size_t n) { return do_new(n); }
void* operator new[](std::size_t n) { return do_new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return do_new_nothrow(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return do_new_nothrow(n); }
void* operator new(std::size_t n, std::align_val_t al) {
  void* p = do_new_aligned(n, al);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n, std::align_val_t al) {
  void* p = do_new_aligned(n, al);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new(std::size_t n, std::align_val_t al, const std::nothrow_t&) noexcept {
  return do_new_aligned(n, al);
}
void* operator new[](std::size_t n, std::align_val_t al, const std::nothrow_t&) noexcept {
  return do_new_aligned(n, al);
}

void operator delete(void* p) noexcept { do_delete(p); }
void operator delete[](void* p) noexcept { do_delete(p); }
void operator delete(void* p, std::size_t) noexcept { do_delete(p); }
void operator delete[](void* p, std::size_t) noexcept { do_delete(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { do_delete(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { do_delete(p); }
void operator delete(void* p, std::align_val_t) noexcept { do_delete(p); }
void operator delete[](void* p, std::align_val_t) noexcept { do_delete(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { do_delete(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { do_delete(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { do_delete(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { do_delete(p); }

#if defined(QF_COUNT_MALLOC)
// glibc exports its allocator under these names; defining malloc & co. in the
// executable interposes them for the whole process (free stays glibc's, which
// accepts these blocks since they come from the same allocator).
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);

void* malloc(std::size_t n) noexcept {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) noexcept {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) noexcept {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
}
#endif
