// qfusion-hil-alloc-probe: checks the LD_PRELOAD allocation counter
// (libqfusion_hil_alloc_count.so) before the HIL tests trust its zero:
// every allocation entry point, called once, must raise this thread's count
// by exactly one. Run as
//   LD_PRELOAD=/path/libqfusion_hil_alloc_count.so qfusion-hil-alloc-probe
// Prints "check: ..." lines; exit 0 iff every entry point was counted.
#include <dlfcn.h>
#include <malloc.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <vector>

namespace {

using CountFn = std::uint64_t (*)();
CountFn g_count = nullptr;
void* volatile g_sink = nullptr;  // keeps every allocation observable (no elision)
void* g_grow = nullptr;           // the buffer "realloc" and "reallocarray" grow

void keep(void* p) { g_sink = p; }

struct Case {
  const char* name;
  void (*run)();
};

const Case kCases[] = {
    {"malloc", [] { void* p = std::malloc(24); keep(p); std::free(p); }},
    {"calloc", [] { void* p = std::calloc(3, 8); keep(p); std::free(p); }},
    {"realloc", [] { void* p = std::realloc(g_grow, 4096); if (p) g_grow = p; keep(p); }},
    {"reallocarray", [] { void* p = reallocarray(g_grow, 2, 8192); if (p) g_grow = p; keep(p); }},
    {"posix_memalign", [] { void* p = nullptr; if (posix_memalign(&p, 64, 100) == 0) keep(p); std::free(p); }},
    {"aligned_alloc", [] { void* p = aligned_alloc(64, 128); keep(p); std::free(p); }},
    {"memalign", [] { void* p = memalign(64, 100); keep(p); std::free(p); }},
    {"valloc", [] { void* p = valloc(100); keep(p); std::free(p); }},
    {"pvalloc", [] { void* p = pvalloc(100); keep(p); std::free(p); }},
    {"operator new", [] { int* p = new int(7); keep(p); delete p; }},
    {"operator new[]", [] { char* p = new char[100]; keep(p); delete[] p; }},
    {"operator new (nothrow)", [] { int* p = new (std::nothrow) int(7); keep(p); delete p; }},
    {"operator new (align_val_t)", [] {
       struct alignas(128) Big { char c[128]; };
       Big* p = new Big;
       keep(p);
       delete p;
     }},
    {"std::string growth", [] { std::string* s = new std::string; keep(s); s->assign(100, 'x'); keep(s->data()); delete s; }},
};

}  // namespace

int main() {
  void* sym = dlsym(RTLD_DEFAULT, "qfusion_alloc_count_this_thread");
  if (sym == nullptr) {
    std::printf("check: FAIL the allocation counter is not preloaded (LD_PRELOAD=libqfusion_hil_alloc_count.so)\n");
    return 1;
  }
  std::memcpy(&g_count, &sym, sizeof g_count);
  g_grow = std::malloc(16);
  int failures = 0;
  for (const Case& c : kCases) {
    const std::uint64_t before = g_count();
    c.run();
    const std::uint64_t d = g_count() - before;
    // std::string growth: new for the object, then one allocation for the buffer.
    const std::uint64_t want = std::strcmp(c.name, "std::string growth") == 0 ? 2 : 1;
    const bool ok = d == want;
    failures += ok ? 0 : 1;
    std::printf("check: %s allocation counter sees %s (%llu counted, %llu expected)\n", ok ? "ok  " : "FAIL", c.name,
                static_cast<unsigned long long>(d), static_cast<unsigned long long>(want));
  }
  std::free(g_grow);
  return failures == 0 ? 0 : 1;
}
