// The checkpoint code of core/ allocates nothing: snapshot, encode, decode,
// compatibility check, resume and restore, with Eigen's malloc check armed and
// the counting global allocator (its own binary: the allocator replacement is
// program-wide).
#include <catch2/catch.hpp>

#include <Eigen/Core>
#include <array>
#include <vector>

#include "counting_allocator.hpp"
#include "engine_helpers.hpp"
#include "qfusion/core/checkpoint.hpp"
#include "qfusion/core/engine.hpp"
#include "recording_sink.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;

TEST_CASE("checkpoint snapshot, serialisation and restore do not allocate", "[alloc][checkpoint]") {
  const Generated gen = generate(clean_gen(30.0, 5));
  EngineConfig cfg;
  cfg.filter.estimate_scale_factor = true;
  HashingSink sink;
  Engine a(cfg, sink), b(cfg, sink);
  std::array<std::uint8_t, kCheckpointSize> buf{};
  EngineSnapshot s, d;
  int ok = 0;
  std::uint64_t bad = 0;

  Eigen::internal::set_is_malloc_allowed(false);
  reset_alloc_counts();
  for (std::size_t i = 0; i < gen.events.size(); ++i) {
    a.on_event(gen.events[i]);
    if (i % 97 != 0) continue;
    a.snapshot(s);
    if (!encode_checkpoint(s, buf.data(), buf.size())) continue;
    if (decode_checkpoint(buf.data(), buf.size(), d) != CheckpointStatus::Ok) continue;
    if (!check_compatible(d, cfg).ok) continue;
    if (b.resume(d, 12.5) && b.restore(d)) ++ok;
    buf[40] ^= 1u;
    bad += decode_checkpoint(buf.data(), buf.size(), d) == CheckpointStatus::BadCrc ? 1u : 0u;
  }
  const AllocCounts c = alloc_counts();
  Eigen::internal::set_is_malloc_allowed(true);

  INFO(c.news << " operator new, " << c.mallocs << " malloc");
  CHECK(c.news == 0);
  CHECK(c.mallocs == 0);
  CHECK(ok > 50);  // the code did run
  CHECK(bad == static_cast<std::uint64_t>(ok));
}
