#pragma once
// End-to-end test support: run the real pmcsim binary in a child (stdin /dev/null, stdout and
// stderr captured separately, an optional RLIMIT_FSIZE set in the child before exec), and
// scratch directories. Processes are ended by their own pid only.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace pmc::e2e {

struct RunResult {
  int exit_code = -1;  // WEXITSTATUS, or -1 when killed by a signal
  int signal = 0;      // the terminating signal, 0 if it exited
  bool timed_out = false;
  std::string out, err;
};

struct RunOptions {
  std::optional<rlim_t> fsize_limit_bytes;  // RLIMIT_FSIZE in the child; SIGXFSZ ignored, so a
                                            // write past it fails with EFBIG like a full disk
  double timeout_s = 120.0;                 // a hung child is killed (SIGKILL) and reported
  std::function<void(pid_t)> on_start;      // called in the parent right after fork (e.g. to
                                            // start a thread that signals the child later)
};

// Splits text into lines, dropping one trailing empty line.
inline std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : text) {
    if (c == '\n') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

[[noreturn]] inline void exec_child(const std::vector<std::string>& argv, int out_fd, int err_fd,
                                    const RunOptions& opt) {
  const int in = ::open("/dev/null", O_RDONLY);
  ::dup2(in, 0);
  ::dup2(out_fd, 1);
  ::dup2(err_fd, 2);
  if (opt.fsize_limit_bytes) {
    ::signal(SIGXFSZ, SIG_IGN);  // inherited across exec
    rlimit rl{*opt.fsize_limit_bytes, *opt.fsize_limit_bytes};
    ::setrlimit(RLIMIT_FSIZE, &rl);
  }
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  ::execv(args[0], args.data());
  ::_exit(127);
}

// Reads both pipes until EOF or the deadline.
inline bool drain(int out_fd, int err_fd, RunResult& r, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  pollfd p[2] = {{out_fd, POLLIN, 0}, {err_fd, POLLIN, 0}};
  int open_fds = 2;
  while (open_fds > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    if (::poll(p, 2, static_cast<int>(left.count())) < 0) continue;
    for (int i = 0; i < 2; ++i) {
      if (p[i].fd < 0 || !(p[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      char buf[4096];
      const ssize_t n = ::read(p[i].fd, buf, sizeof buf);
      if (n <= 0) {
        p[i].fd = -1;
        --open_fds;
      } else {
        (i == 0 ? r.out : r.err).append(buf, static_cast<std::size_t>(n));
      }
    }
  }
  return true;
}

inline RunResult run(const std::vector<std::string>& argv, const RunOptions& opt = {}) {
  RunResult r;
  int out[2], err[2];
  if (::pipe(out) != 0 || ::pipe(err) != 0) return r;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(out[0]);
    ::close(err[0]);
    exec_child(argv, out[1], err[1], opt);
  }
  ::close(out[1]);
  ::close(err[1]);
  if (opt.on_start) opt.on_start(pid);
  if (!drain(out[0], err[0], r, opt.timeout_s)) {
    r.timed_out = true;
    ::kill(pid, SIGKILL);
  }
  ::close(out[0]);
  ::close(err[0]);
  int st = 0;
  ::waitpid(pid, &st, 0);
  if (WIFEXITED(st)) r.exit_code = WEXITSTATUS(st);
  if (WIFSIGNALED(st)) r.signal = WTERMSIG(st);
  return r;
}

// (Built by appending into a sized vector: gcc 12 -O3 -Wnull-dereference misfires on the
// reallocating insert at the front.)
inline std::vector<std::string> pmcsim(const std::vector<std::string>& args) {
  std::vector<std::string> argv(args.size() + 1);
  argv[0] = PMCSIM_EXE;
  for (std::size_t i = 0; i < args.size(); ++i) argv[i + 1] = args[i];
  return argv;
}

// A fresh directory under the system temp dir, removed with its contents at scope exit.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    std::string tmpl =
        (std::filesystem::temp_directory_path() / ("pmc_e2e_" + tag + "_XXXXXX")).string();
    path_ = ::mkdtemp(tmpl.data()) ? tmpl : std::string();
  }
  ~TempDir() {
    std::error_code ec;
    if (!path_.empty()) std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }
  const std::string& path() const { return path_; }
  // Files left in the directory (names only), for "nothing under the final name" checks.
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(path_))
      names.push_back(e.path().filename().string());
    return names;
  }

 private:
  std::string path_;
};

// stdio rather than istreambuf_iterator: gcc 12's -Wnull-dereference misfires on the latter at -O3.
inline std::string read_bytes(const std::string& path) {
  std::string bytes;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return bytes;
  char buf[65536];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) bytes.append(buf, n);
  std::fclose(f);
  return bytes;
}

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

inline bool exists(const std::string& path) { return std::filesystem::exists(path); }

}  // namespace pmc::e2e
