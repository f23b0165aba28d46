// The terminal: ncurses set up for a monitor (no echo, cbreak, no cursor,
// keys without waiting), painting screen_lines() and restoring the terminal
// on close (also from the destructor, so an early return cannot leave the
// tty raw).
#pragma once

#include <string>
#include <vector>

namespace qfusion::monitor {

class CursesView {
 public:
  CursesView() = default;
  CursesView(const CursesView&) = delete;
  CursesView& operator=(const CursesView&) = delete;
  ~CursesView() { close(); }

  // False (with a reason) when stdin / stdout is no terminal ncurses can drive.
  bool open(std::string& error);
  void close();
  int columns() const;
  int rows() const;
  void paint(const std::vector<std::string>& lines);
  // One pending key (ncurses codes), or -1. KEY_RESIZE re-reads the size.
  int key();
  static bool is_resize(int key);

 private:
  bool open_ = false;
  void* screen_ = nullptr;  // the ncurses SCREEN (no curses.h here)
};

}  // namespace qfusion::monitor
