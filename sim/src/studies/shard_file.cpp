// Shard files of a sweep: writing, reading and merging (shard_file.hpp).
#include "qfusion/sim/shard_file.hpp"

#include <charconv>
#include <map>
#include <sstream>

#include "qfusion/sim/json_writer.hpp"

namespace qfusion::sim {

namespace {

constexpr const char* kMagic = "qfusion-shard 1\n";
constexpr std::uint64_t kMaxShards = 1u << 20;

void record(std::string& out, const std::string& name, const std::string& bytes) {
  out += cat({name, " ", std::to_string(bytes.size()), "\n", bytes, "\n"});
}

std::string numbers(const std::vector<double>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i > 0) s += ' ';
    append_number(s, v[i]);
  }
  return s;
}

// Splits on single spaces.
std::vector<std::string> words(const std::string& s) {
  std::vector<std::string> w;
  std::size_t i = 0;
  while (i <= s.size() && !s.empty()) {
    const std::size_t j = s.find(' ', i);
    w.push_back(s.substr(i, j == std::string::npos ? std::string::npos : j - i));
    if (j == std::string::npos) break;
    i = j + 1;
  }
  return w;
}

bool to_u64(const std::string& s, std::uint64_t& v) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && !s.empty();
}

bool to_double(const std::string& s, double& v) {
  if (s == "null") return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && !s.empty();
}

}  // namespace

std::string sweep_shard_text(const SweepPlan& plan, std::uint64_t k, std::uint64_t n,
                             const std::vector<PointResult>& points) {
  std::string out = kMagic;
  record(out, "kind", "sweep");
  record(out, "fingerprint", plan.fingerprint());
  record(out, "shard", cat({std::to_string(k), " ", std::to_string(n)}));
  record(out, "config", plan.config);
  record(out, "config_text", plan.config_text);
  for (const SweepKey& key : plan.keys) {
    std::string s = key.key;
    for (const std::string& v : key.values) s = cat({s, " ", v});
    record(out, "key", s);
  }
  std::string run = cat({std::to_string(plan.runs), " ", std::to_string(plan.seed), " "});
  append_number(run, plan.duration_s);
  run += " ";
  append_number(run, plan.bin_s);
  record(out, "run", run);
  record(out, "at_s", numbers(plan.at_s));
  for (const PointResult& p : points) {
    std::vector<double> v;
    for (const SweepAt& a : p.at) {
      v.insert(v.end(), {a.t_s, a.velocity_rms, a.position_rms, a.velocity_sigma, a.position_sigma,
                         a.classical_velocity_rms, a.classical_position_rms});
    }
    record(out, "point",
           cat({std::to_string(p.index), " ", std::to_string(p.shots), " ", std::to_string(p.accepted), " ",
                std::to_string(p.rejected), " ", std::to_string(p.undetected_wrong), v.empty() ? "" : " ",
                numbers(v)}));
  }
  record(out, "end", std::to_string(points.size()));
  return out;
}

bool parse_sweep_shard(const std::string& text, const std::string& path, SweepShard& out, std::string& error) {
  out = SweepShard{};
  out.path = path;
  auto fail = [&](const std::string& why) {
    error = cat({path, ": not a sweep shard file (", why, ")"});
    return false;
  };
  if (text.compare(0, std::string(kMagic).size(), kMagic) != 0) return fail("no 'qfusion-shard 1' line");
  std::size_t pos = std::string(kMagic).size();
  bool have_run = false, have_shard = false, have_end = false, is_sweep = false;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) return fail("truncated record header");
    const std::vector<std::string> head = words(text.substr(pos, nl - pos));
    std::uint64_t len64 = 0;
    if (head.size() != 2 || !to_u64(head[1], len64) || len64 > text.size() - nl - 1) {
      return fail(cat({"bad record at byte ", std::to_string(pos)}));
    }
    const auto len = static_cast<std::size_t>(len64);  // <= text.size(): fits size_t on 32-bit targets
    if (text.size() - nl - 1 - len < 1 || text[nl + 1 + len] != '\n') {
      return fail(cat({"bad record at byte ", std::to_string(pos)}));
    }
    const std::string& name = head[0];
    const std::string bytes = text.substr(nl + 1, len);
    pos = nl + 1 + len + 1;
    if (have_end) return fail("data after the end record");
    const std::vector<std::string> w = words(bytes);
    if (name == "kind") {
      if (bytes != "sweep") return fail(cat({"kind '", bytes, "', expected 'sweep'"}));
      is_sweep = true;
    } else if (name == "fingerprint") {
      out.fingerprint = bytes;
    } else if (name == "shard") {
      if (w.size() != 2 || !to_u64(w[0], out.k) || !to_u64(w[1], out.n) || out.n == 0 || out.k >= out.n) {
        return fail(cat({"bad shard record '", bytes, "'"}));
      }
      have_shard = true;
    } else if (name == "config") {
      out.plan.config = bytes;
    } else if (name == "config_text") {
      out.plan.config_text = bytes;
    } else if (name == "key") {
      if (w.size() < 2) return fail("key record without values");
      out.plan.keys.push_back(SweepKey{w[0], std::vector<std::string>(w.begin() + 1, w.end())});
    } else if (name == "run") {
      if (w.size() != 4 || !to_u64(w[0], out.plan.runs) || !to_u64(w[1], out.plan.seed) ||
          !to_double(w[2], out.plan.duration_s) || !to_double(w[3], out.plan.bin_s)) {
        return fail(cat({"bad run record '", bytes, "'"}));
      }
      have_run = true;
    } else if (name == "at_s") {
      for (const std::string& s : w) {
        double t = 0.0;
        if (!to_double(s, t)) return fail("bad at_s record");
        out.plan.at_s.push_back(t);
      }
    } else if (name == "point") {
      PointResult p;
      const std::size_t na = out.plan.at_s.size();
      if (w.size() != 5 + 7 * na || !to_u64(w[0], p.index) || !to_u64(w[1], p.shots) || !to_u64(w[2], p.accepted) ||
          !to_u64(w[3], p.rejected) || !to_u64(w[4], p.undetected_wrong)) {
        return fail(cat({"bad point record '", bytes.substr(0, 40), "'"}));
      }
      for (std::size_t i = 0; i < na; ++i) {
        SweepAt a;
        double* f[7] = {&a.t_s,           &a.velocity_rms,           &a.position_rms,          &a.velocity_sigma,
                        &a.position_sigma, &a.classical_velocity_rms, &a.classical_position_rms};
        for (int q = 0; q < 7; ++q) {
          if (!to_double(w[5 + 7 * i + static_cast<std::size_t>(q)], *f[q])) return fail("bad number in a point");
        }
        p.at.push_back(a);
      }
      out.points.push_back(p);
    } else if (name == "end") {
      std::uint64_t count = 0;
      if (!to_u64(bytes, count) || count != out.points.size()) return fail("end record does not match the points");
      have_end = true;
    } else {
      return fail(cat({"unknown record '", name, "'"}));
    }
  }
  if (!is_sweep || !have_shard || !have_run || out.fingerprint.empty() || out.plan.keys.empty()) {
    return fail("a required record is missing");
  }
  if (!have_end) return fail("truncated: no end record (did the job finish?)");
  if (out.plan.fingerprint() != out.fingerprint) return fail("its fingerprint does not match its plan");
  const ShardRange r = shard_range(out.plan.points(), out.k, out.n);
  if (out.points.size() != r.last - r.first) return fail("wrong number of points for its shard");
  for (std::size_t i = 0; i < out.points.size(); ++i) {
    if (out.points[i].index != r.first + i) return fail("points out of order");
  }
  return true;
}

bool merge_sweep_shards(const std::vector<SweepShard>& shards, SweepPlan& plan, std::vector<PointResult>& points,
                        std::string& error) {
  if (shards.empty()) {
    error = "no shard files";
    return false;
  }
  const SweepShard& first = shards.front();
  std::map<std::uint64_t, const SweepShard*> by_k;
  for (const SweepShard& s : shards) {
    if (s.fingerprint != first.fingerprint) {
      error = cat({s.path, " is a shard of a different sweep (fingerprint ", s.fingerprint, ") than ", first.path,
                   " (fingerprint ", first.fingerprint, ")"});
      return false;
    }
    if (s.n != first.n) {
      error = cat({s.path, " is shard ", std::to_string(s.k), "/", std::to_string(s.n), " but ", first.path,
                   " is one of ", std::to_string(first.n), " shards"});
      return false;
    }
    const auto [it, fresh] = by_k.emplace(s.k, &s);
    if (!fresh) {
      error = cat({"duplicate shard ", std::to_string(s.k), "/", std::to_string(s.n), ": ", it->second->path, " and ",
                   s.path});
      return false;
    }
  }
  std::string missing;
  for (std::uint64_t k = 0; k < first.n; ++k) {
    if (by_k.count(k) == 0) missing = cat({missing, missing.empty() ? "" : ", ", std::to_string(k), "/", std::to_string(first.n)});
  }
  if (!missing.empty()) {
    error = cat({"missing shard ", missing, " (have ", std::to_string(by_k.size()), " of ", std::to_string(first.n),
                 ")"});
    return false;
  }
  plan = first.plan;
  points.clear();
  for (const auto& [k, s] : by_k) points.insert(points.end(), s->points.begin(), s->points.end());
  return true;
}

bool parse_shard_spec(const std::string& spec, std::uint64_t& k, std::uint64_t& n, std::string& error) {
  const std::size_t slash = spec.find('/');
  if (slash == std::string::npos || !to_u64(spec.substr(0, slash), k) || !to_u64(spec.substr(slash + 1), n)) {
    error = cat({"--shard must be K/N (shard K of N, 0 <= K < N), got '", spec, "'"});
    return false;
  }
  if (n == 0 || n > kMaxShards) {
    error = cat({"--shard ", spec, ": N must be 1 .. ", std::to_string(kMaxShards)});
    return false;
  }
  if (k >= n) {
    error = cat({"--shard ", spec, ": K out of range (0 <= K < N = ", std::to_string(n), "; K counts from 0)"});
    return false;
  }
  return true;
}

}  // namespace qfusion::sim
