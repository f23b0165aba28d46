// Large-buffer CSV output for qfusion-sim (one fwrite per megabyte).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "qfusion/sim/run.hpp"

namespace qfusion::sim::app {

class BufferedWriter {
 public:
  // Throws std::runtime_error if the file cannot be opened.
  explicit BufferedWriter(const std::string& path, std::size_t buffer_bytes = std::size_t{1} << 20);
  ~BufferedWriter();
  BufferedWriter(const BufferedWriter&) = delete;
  BufferedWriter& operator=(const BufferedWriter&) = delete;

  void put(std::string_view s);
  void put(char c) {
    if (pos_ == buf_.size()) drain();
    buf_[pos_++] = c;
  }
  void put(double x);  // shortest round-trip form
  void put(std::int64_t x);
  void put(std::uint64_t x);
  void put(int x) { put(static_cast<std::int64_t>(x)); }
  void put(unsigned x) { put(static_cast<std::uint64_t>(x)); }

  // Writes everything buffered; throws std::runtime_error on a write error.
  void flush();
  const std::string& path() const { return path_; }

 private:
  void drain();
  void reserve(std::size_t n) {
    if (buf_.size() - pos_ < n) drain();
  }

  std::string path_;
  std::FILE* f_ = nullptr;
  std::vector<char> buf_;
  std::size_t pos_ = 0;
  bool failed_ = false;
};

// Writes the time-series CSV (every `every`-th fused output) and the per-shot
// CSV (every shot status with its truth).
class CsvObserver final : public RunObserver {
 public:
  CsvObserver(const std::string& path, std::uint64_t every, int channels, hal::TimeNs t_start);
  void on_sample(const SampleRecord& rec) override;
  void on_shot(const ShotRecord& rec) override;
  void flush();

 private:
  BufferedWriter series_;
  BufferedWriter shots_;
  std::uint64_t every_ = 1;
  std::uint64_t n_ = 0;
  int channels_ = 1;
  hal::TimeNs t_start_ = 0;
};

}  // namespace qfusion::sim::app
