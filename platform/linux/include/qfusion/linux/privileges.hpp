// Least privilege for qfusiond (docs/linux-backend.md, "Least privilege").
//
// drop_privileges() leaves the process with exactly the capabilities it
// needs (the linux backend: CAP_NET_RAW, plus CAP_SYS_NICE when SCHED_FIFO
// is configured; the sim backend: none) in the effective and permitted sets,
// nothing inheritable or ambient, the bounding set reduced to the same
// (when CAP_SETPCAP allows it), PR_SET_NO_NEW_PRIVS set. Started as root
// with a user name, it switches to that user first, keeping those
// capabilities across the switch (PR_SET_KEEPCAPS). libcap does the work.
#pragma once

#include <string>
#include <vector>

namespace qfusion::linux_backend {

struct PrivilegeRequest {
  std::vector<int> keep;  // capability numbers (CAP_NET_RAW, CAP_SYS_NICE...)
  std::string user;       // switch to this user (needs root); empty: stay
};

struct PrivilegeReport {
  unsigned uid = 0, gid = 0;
  std::string caps;             // the final set, libcap text form ("=" when empty)
  std::string bounding;         // the bounding set's members, or "unchanged (...)"
  bool bounding_reduced = false;
  bool no_new_privs = false;
  std::vector<std::string> notes;  // what could not be done, and why it is harmless
  std::string summary() const;     // one log line
};

bool drop_privileges(const PrivilegeRequest& req, PrivilegeReport& report, std::string& error);

// The capabilities qfusiond needs for a backend and its RT settings.
std::vector<int> required_capabilities(bool linux_backend, int sched_fifo_priority);
// "cap_net_raw,cap_sys_nice" ("none" for an empty list).
std::string capability_names(const std::vector<int>& caps);
// Parses "net_raw,sys_nice" / "cap_net_raw" lists; false on an unknown name.
bool parse_capability_names(const std::string& text, std::vector<int>& out, std::string& error);

}  // namespace qfusion::linux_backend
