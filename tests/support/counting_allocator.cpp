#include "counting_allocator.hpp"

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#define QF_HAVE_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define QF_HAVE_ASAN 1
#endif
#endif

// The dynamic loader and the ASan runtime call malloc before ASan's shadow
// memory exists: the code on that path must not be instrumented.
#if defined(QF_HAVE_ASAN)
#define QF_NOASAN __attribute__((no_sanitize("address")))
#else
#define QF_NOASAN
#endif

#if defined(__GLIBC__)
#define QF_COUNT_MALLOC 1
#include <malloc.h>
#endif

namespace {
using qfusion::testsupport::CAlloc;

constexpr int kFunctions = static_cast<int>(CAlloc::kCount);
// Plain words with the __atomic builtins (not std::atomic, whose member
// functions may be out of line and instrumented).
std::uint64_t g_news = 0;
std::uint64_t g_deletes = 0;
std::uint64_t g_c[kFunctions] = {};

QF_NOASAN void bump(std::uint64_t& c) { __atomic_fetch_add(&c, 1, __ATOMIC_RELAXED); }
QF_NOASAN void count(CAlloc f) { bump(g_c[static_cast<int>(f)]); }
std::uint64_t load_count(const std::uint64_t& c) { return __atomic_load_n(&c, __ATOMIC_RELAXED); }
void clear_count(std::uint64_t& c) { __atomic_store_n(&c, 0, __ATOMIC_RELAXED); }
}  // namespace

// ---- the allocator underneath (what the counting functions forward to) ----
#if defined(QF_COUNT_MALLOC)
extern "C" {
#if defined(QF_HAVE_ASAN)
// ASan's own implementations of the names it intercepts (libasan / the
// compiler-rt runtime export them under these names).
void* __interceptor_malloc(std::size_t);
void* __interceptor_calloc(std::size_t, std::size_t);
void* __interceptor_realloc(void*, std::size_t);
void* __interceptor_reallocarray(void*, std::size_t, std::size_t);
int __interceptor_posix_memalign(void**, std::size_t, std::size_t);
void* __interceptor_aligned_alloc(std::size_t, std::size_t);
void* __interceptor_memalign(std::size_t, std::size_t);
void* __interceptor_valloc(std::size_t);
void* __interceptor_pvalloc(std::size_t);
char* __interceptor_strdup(const char*);
char* __interceptor_strndup(const char*, std::size_t);
#else
// glibc exports its allocator under these names too.
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* __libc_valloc(std::size_t);
void* __libc_pvalloc(std::size_t);
#endif
}

namespace {
#if defined(QF_HAVE_ASAN)
QF_NOASAN void* real_malloc(std::size_t n) { return __interceptor_malloc(n); }
QF_NOASAN void* real_memalign(std::size_t a, std::size_t n) { return __interceptor_memalign(a, n); }
#else
QF_NOASAN void* real_malloc(std::size_t n) { return __libc_malloc(n); }
QF_NOASAN void* real_memalign(std::size_t a, std::size_t n) { return __libc_memalign(a, n); }
#endif
}  // namespace
#else
namespace {
QF_NOASAN void* real_malloc(std::size_t n) { return std::malloc(n); }
QF_NOASAN void* real_memalign(std::size_t a, std::size_t n) { return std::aligned_alloc(a, (n + a - 1) / a * a); }
}  // namespace
#endif

namespace {

void* do_new(std::size_t n) noexcept {
  bump(g_news);
  return real_malloc(n == 0 ? 1 : n);
}

void* do_new_aligned(std::size_t n, std::align_val_t al) noexcept {
  bump(g_news);
  return real_memalign(static_cast<std::size_t>(al), n == 0 ? 1 : n);
}

void* or_throw(void* p) {
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

void do_delete(void* p) noexcept {
  if (p == nullptr) return;
  bump(g_deletes);
  std::free(p);
}
}  // namespace

namespace qfusion::testsupport {
const char* to_string(CAlloc f) {
  switch (f) {
    case CAlloc::Malloc: return "malloc";
    case CAlloc::Calloc: return "calloc";
    case CAlloc::Realloc: return "realloc";
    case CAlloc::Reallocarray: return "reallocarray";
    case CAlloc::PosixMemalign: return "posix_memalign";
    case CAlloc::AlignedAlloc: return "aligned_alloc";
    case CAlloc::Memalign: return "memalign";
    case CAlloc::Valloc: return "valloc";
    case CAlloc::Pvalloc: return "pvalloc";
    case CAlloc::Strdup: return "strdup";
    case CAlloc::Strndup: return "strndup";
    case CAlloc::kCount: break;
  }
  return "?";
}

AllocCounts alloc_counts() {
  AllocCounts c;
  c.news = load_count(g_news);
  c.deletes = load_count(g_deletes);
  for (int i = 0; i < kFunctions; ++i) {
    c.by_function[i] = load_count(g_c[i]);
    c.mallocs += c.by_function[i];
  }
  return c;
}
void reset_alloc_counts() {
  clear_count(g_news);
  clear_count(g_deletes);
  for (auto& c : g_c) clear_count(c);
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
void* operator new(std::size_t n) { return or_throw(do_new(n)); }
void* operator new[](std::size_t n) { return or_throw(do_new(n)); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return do_new(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return do_new(n); }
void* operator new(std::size_t n, std::align_val_t al) { return or_throw(do_new_aligned(n, al)); }
void* operator new[](std::size_t n, std::align_val_t al) { return or_throw(do_new_aligned(n, al)); }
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

// ---- the C allocator (free stays the allocator's own: the blocks are its) ----
#if defined(QF_COUNT_MALLOC)
extern "C" {
QF_NOASAN void* malloc(std::size_t n) noexcept {
  count(CAlloc::Malloc);
  return real_malloc(n);
}
QF_NOASAN void* calloc(std::size_t n, std::size_t m) noexcept {
  count(CAlloc::Calloc);
#if defined(QF_HAVE_ASAN)
  return __interceptor_calloc(n, m);
#else
  return __libc_calloc(n, m);
#endif
}
QF_NOASAN void* realloc(void* p, std::size_t n) noexcept {
  count(CAlloc::Realloc);
#if defined(QF_HAVE_ASAN)
  return __interceptor_realloc(p, n);
#else
  return __libc_realloc(p, n);
#endif
}
QF_NOASAN void* reallocarray(void* p, std::size_t n, std::size_t m) noexcept {
  count(CAlloc::Reallocarray);
#if defined(QF_HAVE_ASAN)
  return __interceptor_reallocarray(p, n, m);
#else
  std::size_t bytes = 0;
  if (__builtin_mul_overflow(n, m, &bytes)) {
    errno = ENOMEM;
    return nullptr;
  }
  return __libc_realloc(p, bytes);
#endif
}
QF_NOASAN int posix_memalign(void** out, std::size_t a, std::size_t n) noexcept {
  count(CAlloc::PosixMemalign);
#if defined(QF_HAVE_ASAN)
  return __interceptor_posix_memalign(out, a, n);
#else
  // The contract of posix_memalign: a power of two multiple of sizeof(void*).
  if (a % sizeof(void*) != 0 || (a & (a - 1)) != 0 || a == 0) return EINVAL;
  void* p = __libc_memalign(a, n);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
#endif
}
QF_NOASAN void* aligned_alloc(std::size_t a, std::size_t n) noexcept {
  count(CAlloc::AlignedAlloc);
#if defined(QF_HAVE_ASAN)
  return __interceptor_aligned_alloc(a, n);
#else
  return __libc_memalign(a, n);  // glibc's aligned_alloc is this function
#endif
}
QF_NOASAN void* memalign(std::size_t a, std::size_t n) noexcept {
  count(CAlloc::Memalign);
  return real_memalign(a, n);
}
QF_NOASAN void* valloc(std::size_t n) noexcept {
  count(CAlloc::Valloc);
#if defined(QF_HAVE_ASAN)
  return __interceptor_valloc(n);
#else
  return __libc_valloc(n);
#endif
}
QF_NOASAN void* pvalloc(std::size_t n) noexcept {
  count(CAlloc::Pvalloc);
#if defined(QF_HAVE_ASAN)
  return __interceptor_pvalloc(n);
#else
  return __libc_pvalloc(n);
#endif
}
#if defined(QF_HAVE_ASAN)
QF_NOASAN char* strdup(const char* s) noexcept {
  count(CAlloc::Strdup);
  return __interceptor_strdup(s);
}
QF_NOASAN char* strndup(const char* s, std::size_t n) noexcept {
  count(CAlloc::Strndup);
  return __interceptor_strndup(s, n);
}
#endif
}
#endif
