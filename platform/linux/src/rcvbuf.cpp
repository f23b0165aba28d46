#include "qfusion/linux/rcvbuf.hpp"

#include <sys/socket.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>

namespace qfusion::linux_backend {

std::size_t rcvbuf_bytes_for(std::size_t frames) {
  constexpr std::size_t kMax = static_cast<std::size_t>(INT_MAX);
  return frames > kMax / kRxFrameBytes ? kMax : frames * kRxFrameBytes;
}

int rcvbuf_request(std::size_t bytes) {
  const std::size_t half = bytes / 2 + bytes % 2;
  return half > static_cast<std::size_t>(INT_MAX / 2) ? INT_MAX / 2 : static_cast<int>(half);
}

long read_rmem_max() {
  std::FILE* f = std::fopen("/proc/sys/net/core/rmem_max", "r");
  if (f == nullptr) return -1;
  long v = -1;
  if (std::fscanf(f, "%ld", &v) != 1) v = -1;
  std::fclose(f);
  return v;
}

bool size_receive_buffer(int fd, std::size_t wanted, bool try_force, RcvbufResult& out, std::string& error) {
  out = RcvbufResult{};
  out.wanted = wanted;
  out.rmem_max = read_rmem_max();
  const int v = rcvbuf_request(wanted);
#ifdef SO_RCVBUFFORCE
  if (try_force && setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &v, sizeof v) == 0) out.forced = true;
#else
  (void)try_force;
#endif
  if (!out.forced && setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &v, sizeof v) < 0) {
    error = std::string("SO_RCVBUF: ") + std::strerror(errno);
    return false;
  }
  int got = 0;
  socklen_t len = sizeof got;
  if (getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &got, &len) < 0) {
    error = std::string("getsockopt(SO_RCVBUF): ") + std::strerror(errno);
    return false;
  }
  out.achieved = got > 0 ? static_cast<std::size_t>(got) : 0;
  if (out.achieved < wanted) {
    char b[400];
    std::snprintf(b, sizeof b,
                  "receive buffer %zu bytes (%zu frames) of the %zu wanted: SO_RCVBUFFORCE not permitted "
                  "(no CAP_NET_ADMIN) and net.core.rmem_max = %ld; a burst above %zu frames is dropped "
                  "(counted in socket_drops); raise it: sysctl -w net.core.rmem_max=%d",
                  out.achieved, out.frames(), wanted, out.rmem_max, out.frames(), v);
    out.warning = b;
  }
  return true;
}

}  // namespace qfusion::linux_backend
