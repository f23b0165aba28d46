#include "qfusion/linux/privileges.hpp"

#include <grp.h>
#include <pwd.h>
#include <sys/capability.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace qfusion::linux_backend {
namespace {

std::string syserr(const std::string& what) { return what + ": " + std::strerror(errno); }

bool kept(const std::vector<int>& keep, int c) { return std::find(keep.begin(), keep.end(), c) != keep.end(); }

std::string cap_name(int c) {
  char* n = cap_to_name(static_cast<cap_value_t>(c));
  std::string s = n ? n : std::to_string(c);
  cap_free(n);
  return s;
}

bool have_effective(cap_value_t c) {
  cap_t cur = cap_get_proc();
  if (cur == nullptr) return false;
  cap_flag_value_t v = CAP_CLEAR;
  cap_get_flag(cur, c, CAP_EFFECTIVE, &v);
  cap_free(cur);
  return v == CAP_SET;
}

bool switch_user(const std::string& name, std::string& error) {
  if (::geteuid() != 0) {
    error = "--user " + name + " needs to be started as root (running as uid " + std::to_string(::geteuid()) + ")";
    return false;
  }
  errno = 0;
  const passwd* pw = ::getpwnam(name.c_str());
  if (pw == nullptr) {
    error = "--user " + name + ": no such user";
    return false;
  }
  const uid_t uid = pw->pw_uid;
  const gid_t gid = pw->pw_gid;
  if (uid == 0) {
    error = "--user " + name + ": is uid 0; name an unprivileged user";
    return false;
  }
  // Keep the permitted set across setuid; the effective set is rebuilt below.
  if (::prctl(PR_SET_KEEPCAPS, 1L, 0L, 0L, 0L) != 0) {
    error = syserr("prctl(PR_SET_KEEPCAPS)");
    return false;
  }
  // The user's own supplementary groups (e.g. the group owning /dev/gpiochip*).
  if (::initgroups(name.c_str(), gid) != 0) {
    error = syserr("initgroups(" + name + ")");
    return false;
  }
  if (::setresgid(gid, gid, gid) != 0) {
    error = syserr("setresgid(" + std::to_string(gid) + ")");
    return false;
  }
  if (::setresuid(uid, uid, uid) != 0) {
    error = syserr("setresuid(" + std::to_string(uid) + ")");
    return false;
  }
  ::prctl(PR_SET_KEEPCAPS, 0L, 0L, 0L, 0L);
  return true;
}

}  // namespace

std::vector<int> required_capabilities(bool linux_backend, int sched_fifo_priority) {
  std::vector<int> caps;
  if (!linux_backend) return caps;
  caps.push_back(CAP_NET_RAW);
  if (sched_fifo_priority > 0) caps.push_back(CAP_SYS_NICE);
  return caps;
}

std::string capability_names(const std::vector<int>& caps) {
  if (caps.empty()) return "none";
  std::string s;
  for (int c : caps) {
    if (!s.empty()) s += ',';
    s += cap_name(c);
  }
  return s;
}

bool parse_capability_names(const std::string& text, std::vector<int>& out, std::string& error) {
  out.clear();
  std::size_t pos = 0;
  while (pos <= text.size() && !text.empty()) {
    const std::size_t comma = text.find(',', pos);
    std::string name = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    if (name.rfind("cap_", 0) != 0) name.insert(0, "cap_");
    cap_value_t v = 0;
    if (cap_from_name(name.c_str(), &v) != 0) {
      error = "unknown capability '" + name + "'";
      return false;
    }
    out.push_back(static_cast<int>(v));
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return true;
}

std::string PrivilegeReport::summary() const {
  std::string s = "privileges: uid " + std::to_string(uid) + " gid " + std::to_string(gid) + ", capabilities " +
                  (caps.empty() || caps == "=" ? std::string("none") : caps) + ", bounding set " + bounding +
                  ", no_new_privs " + (no_new_privs ? "1" : "0");
  for (const auto& n : notes) {
    s += "; ";
    s += n;
  }
  return s;
}

bool drop_privileges(const PrivilegeRequest& req, PrivilegeReport& r, std::string& error) {
  const cap_value_t last = cap_max_bits();

  // 1. The bounding set, while CAP_SETPCAP may still be effective (root).
  if (have_effective(CAP_SETPCAP)) {
    for (cap_value_t c = 0; c < last; ++c) {
      if (kept(req.keep, c) || cap_get_bound(c) != 1) continue;
      if (cap_drop_bound(c) != 0) {
        error = syserr("cap_drop_bound(" + cap_name(c) + ")");
        return false;
      }
    }
    r.bounding_reduced = true;
  }

  // 2. The user, keeping the permitted set across the switch.
  if (!req.user.empty() && !switch_user(req.user, error)) return false;

  // 3. Exactly `keep` in effective + permitted (those we still have), nothing
  //    inheritable; then no ambient capabilities.
  cap_t cur = cap_get_proc();
  cap_t want = cap_init();
  if (cur == nullptr || want == nullptr) {
    error = syserr("cap_get_proc");
    if (cur) cap_free(cur);
    if (want) cap_free(want);
    return false;
  }
  std::vector<cap_value_t> set;
  for (int c : req.keep) {
    cap_flag_value_t p = CAP_CLEAR;
    cap_get_flag(cur, static_cast<cap_value_t>(c), CAP_PERMITTED, &p);
    if (p == CAP_SET) {
      set.push_back(static_cast<cap_value_t>(c));
    } else {
      r.notes.push_back(cap_name(c) + " wanted but not permitted (not granted to this process)");
    }
  }
  if (!set.empty()) {
    cap_set_flag(want, CAP_EFFECTIVE, static_cast<int>(set.size()), set.data(), CAP_SET);
    cap_set_flag(want, CAP_PERMITTED, static_cast<int>(set.size()), set.data(), CAP_SET);
  }
  const int rc = cap_set_proc(want);
  cap_free(cur);
  cap_free(want);
  if (rc != 0) {
    error = syserr("cap_set_proc");
    return false;
  }
  if (CAP_AMBIENT_SUPPORTED() && cap_reset_ambient() != 0) {
    error = syserr("cap_reset_ambient");
    return false;
  }

  // 4. No execve() can ever grant anything again.
  if (::prctl(PR_SET_NO_NEW_PRIVS, 1L, 0L, 0L, 0L) != 0) {
    error = syserr("prctl(PR_SET_NO_NEW_PRIVS)");
    return false;
  }

  // The report: what the kernel now says.
  r.uid = ::getuid();
  r.gid = ::getgid();
  r.no_new_privs = ::prctl(PR_GET_NO_NEW_PRIVS, 0L, 0L, 0L, 0L) == 1;
  cap_t fin = cap_get_proc();
  char* text = fin ? cap_to_text(fin, nullptr) : nullptr;
  r.caps = text ? text : "?";
  if (text) cap_free(text);
  if (fin) cap_free(fin);
  std::vector<int> bound;
  for (cap_value_t c = 0; c < last; ++c)
    if (cap_get_bound(c) == 1) bound.push_back(c);
  if (r.bounding_reduced) {
    r.bounding = capability_names(bound);
  } else {
    r.bounding = "unchanged (" + std::to_string(bound.size()) + " capabilities)";
    r.notes.push_back("bounding set not reduced: no CAP_SETPCAP (harmless: no_new_privs blocks every gain on exec)");
  }
  return true;
}

}  // namespace qfusion::linux_backend
