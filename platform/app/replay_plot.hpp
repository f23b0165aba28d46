// qfusion-replay --plot: the session's picture, drawn by scripts/plot_session.py
// (Python with matplotlib) from the replay's CSVs.
#pragma once

#include <string>

namespace qfusion::app {

// A private directory under $TMPDIR (default /tmp), removed with its files
// (not recursively: the CSVs only) when this goes out of scope.
class TempDir {
 public:
  TempDir() = default;
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir();
  bool make(const char* prefix, std::string& err);
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// The drawing script: $QFUSION_PLOT_SESSION if set, else the source tree's
// scripts/plot_session.py (QFUSION_PLOT_SESSION_SCRIPT, compiled in).
// Empty, with the reason in err, if neither exists.
std::string plot_script(std::string& err);

// Runs /usr/bin/python3 SCRIPT FUSED_CSV -o PNG (the shots file beside
// FUSED_CSV); its summary line goes to stdout unless quiet. False, with the
// reason in err, if it cannot start or exits non-zero.
bool draw_session(const std::string& fused_csv, const std::string& png, bool quiet, std::string& err);

}  // namespace qfusion::app
