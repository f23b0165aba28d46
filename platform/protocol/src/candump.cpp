#include "qfusion/protocol/candump.hpp"

#include <istream>

namespace qfusion::protocol {
// skeleton: implementation follows
int format_candump_line(char*, std::size_t, hal::TimeNs, const char*, const CanFrame&) { return -1; }
CandumpParseResult parse_candump_line(std::string_view, CandumpRecord&) { return {}; }
CandumpLog read_candump(std::istream&) { return {}; }
bool read_candump_file(const std::string&, CandumpLog&, std::string&) { return false; }
}  // namespace qfusion::protocol
