// The gpio-sim line qfusion-sim-feed drives: writing "pull-up" / "pull-down"
// to the line's sysfs "pull" attribute makes the edges the daemon sees.
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

namespace qfusion::sim_feed {

class Pull {
 public:
  bool open(const std::string& path, std::string& err) {
    if (path.empty()) return true;
    f_ = std::fopen(path.c_str(), "w");
    if (!f_) {
      err = "--gpio-pull " + path + ": " + std::strerror(errno);
      return false;
    }
    set(false);
    return true;
  }
  void set(bool up) {
    if (!f_) return;
    std::fputs(up ? "pull-up" : "pull-down", f_);
    std::fflush(f_);
    std::rewind(f_);
    edges_ += up ? 1 : 0;
  }
  int edges() const { return edges_; }
  ~Pull() {
    if (f_) std::fclose(f_);
  }

 private:
  std::FILE* f_ = nullptr;
  int edges_ = 0;
};

}  // namespace qfusion::sim_feed
