// Shard files of a sweep (qfusion-sim sweep --shard K/N, qfusion-sim merge;
// docs/montecarlo-schema.md "Shard files").
//
// A shard file is the line "qfusion-shard 1", then records "NAME LEN\n"
// followed by LEN bytes and a newline: the plan (so merge needs nothing
// else), the study's fingerprint, "K N", and one record per point with its
// numbers in shortest round-trip form. Merging checks that every shard is
// of the same sweep (fingerprint and N), that no K comes twice and none is
// missing, and that each shard holds exactly its block of points.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "qfusion/sim/sweep.hpp"

namespace qfusion::sim {

struct SweepShard {
  std::string path;                 // for messages
  SweepPlan plan;
  std::string fingerprint;
  std::uint64_t k = 0;
  std::uint64_t n = 1;
  std::vector<PointResult> points;  // shard_range(plan.points(), k, n), in order
};

std::string sweep_shard_text(const SweepPlan& plan, std::uint64_t k, std::uint64_t n,
                             const std::vector<PointResult>& points);

// False with a message naming `path` when the text is not a shard file.
bool parse_sweep_shard(const std::string& text, const std::string& path, SweepShard& out, std::string& error);

// All N shards of one sweep, in any order -> the plan and every point in
// index order. False with a message (missing shard, duplicate shard,
// shards of different sweeps) otherwise.
bool merge_sweep_shards(const std::vector<SweepShard>& shards, SweepPlan& plan, std::vector<PointResult>& points,
                        std::string& error);

// "K/N" -> k, n (0 <= K < N, N >= 1); false with a message otherwise.
bool parse_shard_spec(const std::string& spec, std::uint64_t& k, std::uint64_t& n, std::string& error);

}  // namespace qfusion::sim
