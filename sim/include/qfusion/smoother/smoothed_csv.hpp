// The smoothed time series as CSV (docs/simulation.md and docs/replay.md
// name the columns): one row per classical sample, every value with %.17g.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "qfusion/smoother/rts_smoother.hpp"

namespace qfusion::smoother {

struct SmoothedCsvFormat {
  // true: the first column is t_s, seconds since t_origin_ns (qfusion-sim
  // run's time series); false: t_ns, the engine's own stamp (qfusion-replay).
  bool seconds = false;
  std::int64_t t_origin_ns = 0;
  std::uint64_t every = 1;                // every N-th sample
  std::vector<std::string> extra_names;   // columns for SmoothedSample::extra, appended
};

class SmoothedCsv final : public SmoothedSink {
 public:
  SmoothedCsv() = default;
  ~SmoothedCsv() override;
  SmoothedCsv(const SmoothedCsv&) = delete;
  SmoothedCsv& operator=(const SmoothedCsv&) = delete;

  bool open(const std::string& path, const SmoothedCsvFormat& fmt, std::string& err);
  void on_smoothed(const SmoothedSample& s) override;
  // false (with err) when a write failed.
  bool close(std::string& err);

 private:
  std::FILE* f_ = nullptr;
  std::string path_;
  SmoothedCsvFormat fmt_{};
  std::uint64_t n_ = 0;
};

}  // namespace qfusion::smoother
