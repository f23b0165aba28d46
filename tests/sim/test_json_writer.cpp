// sim/json_writer.hpp, the writer of every study's JSON: string escaping,
// the number format (shortest round trip, null for NaN and infinities) and
// the layout the committed results (docs/results/*.json) are written in.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "qfusion/sim/json_writer.hpp"

using qfusion::sim::JsonWriter;

namespace {

std::string json_string(std::string_view s) {
  std::string o;
  qfusion::sim::append_json_string(o, s);
  return o;
}

std::string number(double x) {
  std::string o;
  qfusion::sim::append_number(o, x);
  return o;
}

}  // namespace

TEST_CASE("json strings escape quotes, backslashes and control characters") {
  CHECK(json_string("plain") == "\"plain\"");
  CHECK(json_string("a\"b") == "\"a\\\"b\"");
  CHECK(json_string("a\\b") == "\"a\\\\b\"");
  CHECK(json_string("l1\nl2\tx") == "\"l1\\nl2\\tx\"");
  CHECK(json_string(std::string_view("\x01\x1f\r", 3)) == "\"\\u0001\\u001f\\u000d\"");
  CHECK(json_string(std::string_view("\0", 1)) == "\"\\u0000\"");
  CHECK(json_string("\x7f \xc3\xa9") == "\"\x7f \xc3\xa9\"");  // DEL and UTF-8 pass as they are
  CHECK(json_string("") == "\"\"");
}

TEST_CASE("json numbers are the shortest round-trip form, null when not finite") {
  CHECK(number(0.1) == "0.1");
  CHECK(number(1.0) == "1");
  CHECK(number(-0.0) == "-0");
  CHECK(number(123456.0) == "123456");
  CHECK(number(1e21) == "1e+21");
  CHECK(number(1e-7) == "1e-07");
  CHECK(number(0.1 + 0.2) == "0.30000000000000004");
  CHECK(number(5e-324) == "5e-324");
  CHECK(number(std::numeric_limits<double>::max()) == "1.7976931348623157e+308");
  CHECK(number(std::nan("")) == "null");
  CHECK(number(std::numeric_limits<double>::infinity()) == "null");
  CHECK(number(-std::numeric_limits<double>::infinity()) == "null");
  JsonWriter j;
  j.begin_array();
  j.value(std::uint64_t{18446744073709551615u}).value(std::int64_t{-9223372036854775807 - 1}).value(-3).value(7u);
  j.end_array();
  CHECK(j.str() == "[18446744073709551615, -9223372036854775808, -3, 7]");
}

TEST_CASE("json layout: members on their own lines, number arrays on one line") {
  JsonWriter j;
  j.begin_object();
  j.field("a", 1.5);
  j.array("b", std::vector<double>{1.0, 2.0});
  j.key("c").begin_object().field("d", "x").end_object();
  j.key("e").begin_array();
  j.begin_object().field("f", true).end_object();
  j.begin_object().end_object();
  j.end_array();
  j.key("g").null();
  j.key("h").begin_array().end_array();
  j.key("i").number_array(3, [](std::size_t k) { return 0.5 * static_cast<double>(k); });
  j.key("s").value(std::string("v"));
  j.end_object();
  CHECK(j.str() ==
        "{\n"
        "  \"a\": 1.5,\n"
        "  \"b\": [1, 2],\n"
        "  \"c\": {\n"
        "    \"d\": \"x\"\n"
        "  },\n"
        "  \"e\": [\n"
        "    {\n"
        "      \"f\": true\n"
        "    },\n"
        "    {}\n"
        "  ],\n"
        "  \"g\": null,\n"
        "  \"h\": [],\n"
        "  \"i\": [0, 0.5, 1],\n"
        "  \"s\": \"v\"\n"
        "}");
}

TEST_CASE("json keys are escaped like strings") {
  JsonWriter j;
  j.begin_object().field("k\"1", 0.0).end_object();
  CHECK(j.str() == "{\n  \"k\\\"1\": 0\n}");
}
