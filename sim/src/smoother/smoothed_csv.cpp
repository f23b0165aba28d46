#include "qfusion/smoother/smoothed_csv.hpp"

#include <cinttypes>

namespace qfusion::smoother {

SmoothedCsv::~SmoothedCsv() {
  if (f_ != nullptr) std::fclose(f_);
}

bool SmoothedCsv::open(const std::string& path, const SmoothedCsvFormat& fmt, std::string& err) {
  fmt_ = fmt;
  if (fmt_.every == 0) fmt_.every = 1;
  path_ = path;
  f_ = std::fopen(path.c_str(), "w");
  if (f_ == nullptr) {
    err = "cannot create " + path;
    return false;
  }
  std::fputs(fmt_.seconds ? "t_s" : "t_ns", f_);
  std::fputs(",accel,accel_sigma,velocity,velocity_sigma,position,position_sigma,bias,bias_sigma,scale_factor,"
             "scale_factor_sigma",
             f_);
  for (const std::string& n : fmt_.extra_names) std::fprintf(f_, ",%s", n.c_str());
  std::fputc('\n', f_);
  return true;
}

void SmoothedCsv::on_smoothed(const SmoothedSample& s) {
  if (f_ == nullptr || n_++ % fmt_.every != 0) return;
  if (fmt_.seconds) {
    std::fprintf(f_, "%.17g", static_cast<double>(s.t_ns - fmt_.t_origin_ns) / 1e9);
  } else {
    std::fprintf(f_, "%" PRId64, s.t_ns);
  }
  std::fprintf(f_, ",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", s.accel, s.accel_sigma, s.velocity,
               s.velocity_sigma, s.position, s.position_sigma, s.bias, s.bias_sigma, s.scale_factor,
               s.scale_factor_sigma);
  for (std::size_t i = 0; i < fmt_.extra_names.size() && i < static_cast<std::size_t>(kMaxExtra); ++i) {
    std::fprintf(f_, ",%.17g", s.extra[i]);
  }
  std::fputc('\n', f_);
}

bool SmoothedCsv::close(std::string& err) {
  if (f_ == nullptr) return true;
  const bool bad = std::ferror(f_) != 0;
  const bool closed = std::fclose(f_) == 0;
  f_ = nullptr;
  if (bad || !closed) {
    err = "cannot write " + path_;
    return false;
  }
  return true;
}

}  // namespace qfusion::smoother
