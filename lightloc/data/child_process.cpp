// fork + pipe: the child writes one tag byte ('O' result, 'I' InputError, 'E' other error) and its
// payload, then _exits 0; anything else the parent sees (a signal, another exit status, no tag) is
// a ChildProcessFailure. The parent reads while it waits, so a reply larger than the pipe's buffer
// cannot deadlock the two.
#include "lightloc/data/child_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <exception>

namespace lightloc::data {

namespace {

// Writes all of `bytes` to `fd`; false when the parent is gone (the child then exits anyway).
bool writeAll(int fd, const char* bytes, size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, bytes, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    bytes += n;
    size -= static_cast<size_t>(n);
  }
  return true;
}

// The child's side: never returns, never throws (an exception must not unwind into the caller's copy).
[[noreturn]] void runChild(int fd, const std::function<std::string()>& work) {
  char tag = 'E';
  std::string payload;
  try {
    payload = work();
    tag = 'O';
  } catch (const InputError& e) {
    tag = 'I';
    payload = e.what();
  } catch (const std::exception& e) {
    payload = e.what();
  } catch (...) {
    payload = "unknown exception";
  }
  const bool sent = writeAll(fd, &tag, 1) && writeAll(fd, payload.data(), payload.size());
  ::close(fd);
  ::_exit(sent ? 0 : 3);
}

// Waits for `pid`, retrying on EINTR; returns its wait status.
int reap(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return status;
}

}  // namespace

std::string runInChildProcess(const std::function<std::string()>& work, std::chrono::milliseconds timeout) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw Error(std::string("cannot create a pipe: ") + std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw Error(std::string("cannot start a child process: ") + std::strerror(err));
  }
  if (pid == 0) {
    ::close(fds[0]);
    runChild(fds[1], work);
  }
  ::close(fds[1]);

  std::string reply;
  bool timed_out = false;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  char buffer[65536];
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::min<long long>(left.count(), 1 << 30)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) continue;  // the deadline is checked at the top
    const ssize_t n = ready < 0 ? -1 : ::read(fds[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // end of file: the child closed its side (exited or died)
    reply.append(buffer, static_cast<size_t>(n));
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  const int status = reap(pid);

  if (timed_out) {
    throw ChildProcessFailure("did not finish within " + std::to_string((timeout.count() + 999) / 1000) +
                              " s and was killed");
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    throw ChildProcessFailure("was killed by signal " + std::to_string(sig) + " (" + ::strsignal(sig) + ")");
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw ChildProcessFailure("exited with status " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1));
  }
  if (reply.empty()) throw ChildProcessFailure("exited without a reply");
  const char tag = reply[0];
  reply.erase(0, 1);
  if (tag == 'O') return reply;
  if (tag == 'I') throw InputError(reply);
  if (tag == 'E') throw Error(reply);
  throw ChildProcessFailure("sent a malformed reply");
}

}  // namespace lightloc::data
