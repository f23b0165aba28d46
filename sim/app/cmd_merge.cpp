// qfusion-sim merge SHARD... [--json OUT.json] [--csv OUT.csv]
//
// Combines the shard files of one sweep (qfusion-sim sweep --shard K/N) into
// the JSON and CSV the unsharded sweep writes, byte for byte. Refuses a
// missing or duplicate shard, shards of different sweeps, and files that are
// not (complete) shard files.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cmd_sweep.hpp"
#include "qfusion/sim/shard_file.hpp"
#include "qfusion/sim/sweep.hpp"

namespace qfusion::sim::app {

namespace {

struct MergeArgs {
  std::vector<std::string> shards;
  std::string json;
  std::string csv;
};

bool read_text(const std::string& path, std::string& out) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return false;
  out.clear();
  char buf[65536];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
  const bool ok = std::ferror(f) == 0;
  std::fclose(f);
  return ok;
}

bool write_text(const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return false;
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  return std::fclose(f) == 0 && ok;
}

int run_merge(const MergeArgs& a) {
  if (a.json.empty() && a.csv.empty()) {
    std::fprintf(stderr, "qfusion-sim merge: nothing to write: give --json and/or --csv\n");
    return 2;
  }
  std::vector<SweepShard> shards;
  for (const std::string& path : a.shards) {
    std::string text, err;
    if (!read_text(path, text)) {
      std::fprintf(stderr, "qfusion-sim merge: cannot read shard file %s\n", path.c_str());
      return 2;
    }
    SweepShard s;
    if (!parse_sweep_shard(text, path, s, err)) {
      std::fprintf(stderr, "qfusion-sim merge: %s\n", err.c_str());
      return 2;
    }
    shards.push_back(std::move(s));
  }
  SweepPlan plan;
  std::vector<PointResult> points;
  std::string err;
  if (!merge_sweep_shards(shards, plan, points, err)) {
    std::fprintf(stderr, "qfusion-sim merge: %s\n", err.c_str());
    return 2;
  }
  if (!a.json.empty() && !write_text(a.json, sweep_json(plan, points))) {
    std::fprintf(stderr, "qfusion-sim merge: cannot write %s\n", a.json.c_str());
    return 1;
  }
  if (!a.csv.empty() && !write_text(a.csv, sweep_csv(plan, points))) {
    std::fprintf(stderr, "qfusion-sim merge: cannot write %s\n", a.csv.c_str());
    return 1;
  }
  return 0;
}

}  // namespace

Subcommand add_merge_command(CLI::App& app) {
  auto a = std::make_shared<MergeArgs>();
  CLI::App* c = app.add_subcommand("merge", "Merge the shard files of a sweep into its JSON and CSV");
  c->add_option("shards", a->shards, "Shard files (qfusion-sim sweep --shard K/N --shard-file FILE), all N of them")
      ->required();
  c->add_option("--json", a->json, "Write the merged JSON");
  c->add_option("--csv", a->csv, "Write the merged CSV");
  return Subcommand{c, [a] { return run_merge(*a); }};
}

}  // namespace qfusion::sim::app
