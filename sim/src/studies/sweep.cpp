// The sweep's grid, its per-point reduction and its JSON and CSV.
#include "qfusion/sim/sweep.hpp"

#include <charconv>
#include <cstdio>

#include "qfusion/sim/json_writer.hpp"

namespace qfusion::sim {

std::size_t SweepPlan::points() const {
  if (keys.empty()) return 0;
  std::size_t p = 1;
  for (const SweepKey& k : keys) p *= k.values.size();
  return p;
}

std::vector<std::size_t> SweepPlan::coords(std::size_t p) const {
  std::vector<std::size_t> c(keys.size(), 0);
  for (std::size_t i = keys.size(); i-- > 0;) {
    const std::size_t n = keys[i].values.size();
    c[i] = p % n;
    p /= n;
  }
  return c;
}

std::string SweepPlan::fingerprint() const {
  std::string canon = "qfusion.sweep 1\n";
  canon += config;
  canon += '\n';
  canon += config_text;
  canon += '\n';
  for (const SweepKey& k : keys) {
    canon += k.key;
    canon += '=';
    for (const std::string& v : k.values) {
      canon += v;
      canon += ',';
    }
    canon += "\n";
  }
  canon += std::to_string(runs);
  canon += ' ';
  canon += std::to_string(seed);
  canon += ' ';
  append_number(canon, duration_s);
  canon += " ";
  append_number(canon, bin_s);
  for (double t : at_s) {
    canon += " ";
    append_number(canon, t);
  }
  std::uint64_t h = 14695981039346656037ull;
  for (const char ch : canon) {
    h ^= static_cast<unsigned char>(ch);
    h *= 1099511628211ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

PointResult point_result(const SweepPlan& plan, std::uint64_t index, const CampaignResult& r) {
  PointResult p;
  p.index = index;
  for (double t : plan.at_s) {
    SweepAt a;
    const std::size_t b = r.bin_at(t);
    a.t_s = b < r.bins ? r.t_s[b] : t;
    a.velocity_rms = r.rms_at(b, RunBins::kFusedV);
    a.position_rms = r.rms_at(b, RunBins::kFusedP);
    a.velocity_sigma = r.rms_pred(b, kPredVelocity);
    a.position_sigma = r.rms_pred(b, kPredPosition);
    a.classical_velocity_rms = r.rms_at(b, RunBins::kClassicalV);
    a.classical_position_rms = r.rms_at(b, RunBins::kClassicalP);
    p.at.push_back(a);
  }
  p.shots = r.fringes.shots;
  p.accepted = r.fringes.accepted;
  p.rejected = r.fringes.rejected;
  p.undetected_wrong = r.fringes.undetected_wrong;
  return p;
}

ShardRange shard_range(std::uint64_t items, std::uint64_t k, std::uint64_t n) {
  // items * k fits: items is a grid size (far below 2^32) and k < n <= 2^20.
  return ShardRange{items * k / n, items * (k + 1) / n};
}

bool sweep_value_number(const std::string& v, double& out) {
  const char* end = v.data() + v.size();
  const auto r = std::from_chars(v.data(), end, out);
  return r.ec == std::errc() && r.ptr == end && !v.empty();
}

namespace {

void put_value(JsonWriter& j, const std::string& v) {
  double x = 0.0;
  if (sweep_value_number(v, x)) {
    j.value(x);
  } else if (v == "true" || v == "false") {
    j.value(v == "true");
  } else {
    j.value(v);
  }
}

constexpr const char* kAtNames[] = {"velocity_rms",   "position_rms",           "velocity_sigma",
                                    "position_sigma", "classical_velocity_rms", "classical_position_rms"};

double at_field(const SweepAt& a, int f) {
  switch (f) {
    case 0: return a.velocity_rms;
    case 1: return a.position_rms;
    case 2: return a.velocity_sigma;
    case 3: return a.position_sigma;
    case 4: return a.classical_velocity_rms;
    default: return a.classical_position_rms;
  }
}

}  // namespace

std::string sweep_json(const SweepPlan& plan, const std::vector<PointResult>& points) {
  JsonWriter j;
  j.begin_object();
  j.field("schema", "qfusion.sweep");
  j.field("version", 1);
  j.field("config", plan.config);
  j.field("fingerprint", plan.fingerprint());
  j.field("runs", plan.runs);
  j.field("duration_s", plan.duration_s);
  j.field("seed", plan.seed);
  j.field("bin_s", plan.bin_s);
  j.field("common_random_numbers", true);
  j.array("at_s", plan.at_s);
  j.key("keys");
  j.begin_array();
  for (const SweepKey& k : plan.keys) {
    j.begin_object();
    j.field("key", k.key);
    j.key("values");
    j.begin_array();
    for (const std::string& v : k.values) put_value(j, v);
    j.end_array();
    j.end_object();
  }
  j.end_array();
  j.key("points");
  j.begin_array();
  for (const PointResult& p : points) {
    const std::vector<std::size_t> c = plan.coords(static_cast<std::size_t>(p.index));
    j.begin_object();
    j.field("index", p.index);
    j.key("values");
    j.begin_array();
    for (std::size_t i = 0; i < c.size(); ++i) put_value(j, plan.keys[i].values[c[i]]);
    j.end_array();
    j.key("at");
    j.begin_array();
    for (const SweepAt& a : p.at) {
      j.begin_object();
      j.field("t_s", a.t_s);
      for (int f = 0; f < 6; ++f) j.field(kAtNames[f], at_field(a, f));
      j.end_object();
    }
    j.end_array();
    j.key("fringes");
    j.begin_object();
    j.field("shots", p.shots);
    j.field("accepted", p.accepted);
    j.field("rejected", p.rejected);
    j.field("undetected_wrong", p.undetected_wrong);
    j.end_object();
    j.end_object();
  }
  j.end_array();
  j.end_object();
  std::string out = j.take();
  out += '\n';
  return out;
}

std::string sweep_csv(const SweepPlan& plan, const std::vector<PointResult>& points) {
  std::string out = "index";
  for (const SweepKey& k : plan.keys) {
    out += ',';
    out += k.key;
  }
  for (double t : plan.at_s) {
    for (const char* name : kAtNames) {
      out += ",";
      out += name;
      out += "@";
      append_number(out, t);
    }
  }
  out += ",shots,accepted,rejected,undetected_wrong\n";
  for (const PointResult& p : points) {
    out += std::to_string(p.index);
    const std::vector<std::size_t> c = plan.coords(static_cast<std::size_t>(p.index));
    for (std::size_t i = 0; i < c.size(); ++i) {
      out += ',';
      out += plan.keys[i].values[c[i]];
    }
    for (const SweepAt& a : p.at) {
      for (int f = 0; f < 6; ++f) {
        out += ",";
        append_number(out, at_field(a, f));
      }
    }
    for (const std::uint64_t x : {p.shots, p.accepted, p.rejected, p.undetected_wrong}) {
      out += ',';
      out += std::to_string(x);
    }
    out += '\n';
  }
  return out;
}

}  // namespace qfusion::sim
