#include "qfusion/monitor/curses_view.hpp"

#include <curses.h>
#include <unistd.h>

#include <cstdio>

namespace qfusion::monitor {

bool CursesView::open(std::string& error) {
  if (!isatty(STDIN_FILENO) || !isatty(STDOUT_FILENO)) {
    error = "stdin / stdout is not a terminal (use --no-ui with --dump for scripts)";
    return false;
  }
  // newterm, not initscr: initscr exits the process on an unknown TERM.
  SCREEN* screen = newterm(nullptr, stdout, stdin);
  if (screen == nullptr) {
    error = "cannot set up the terminal (TERM unknown to terminfo?)";
    return false;
  }
  screen_ = screen;
  open_ = true;
  cbreak();
  noecho();
  nodelay(stdscr, TRUE);
  keypad(stdscr, TRUE);
  curs_set(0);
  return true;
}

void CursesView::close() {
  if (!open_) return;
  endwin();
  delscreen(static_cast<SCREEN*>(screen_));
  screen_ = nullptr;
  open_ = false;
}

int CursesView::columns() const { return COLS; }
int CursesView::rows() const { return LINES; }

void CursesView::paint(const std::vector<std::string>& lines) {
  erase();
  for (int r = 0; r < static_cast<int>(lines.size()) && r < LINES; ++r) mvaddnstr(r, 0, lines[static_cast<std::size_t>(r)].c_str(), COLS);
  refresh();
}

int CursesView::key() {
  const int k = getch();
  return k == ERR ? -1 : k;
}

bool CursesView::is_resize(int key) { return key == KEY_RESIZE; }

}  // namespace qfusion::monitor
