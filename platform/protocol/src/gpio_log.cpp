#include "qfusion/protocol/gpio_log.hpp"

#include <istream>

namespace qfusion::protocol {
// skeleton: implementation follows
void set_chip(GpioEdge&, const char*) {}
int format_edge_line(char*, std::size_t, const GpioEdge&) { return -1; }
EdgeParseResult parse_edge_line(std::string_view, GpioEdge&) { return {}; }
EdgeLog read_edge_log(std::istream&) { return {}; }
bool read_edge_log_file(const std::string&, EdgeLog&, std::string&) { return false; }
}  // namespace qfusion::protocol
