#include "run_matrix.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <thread>

#include "cli_common.h"

extern char** environ;

namespace pantilt::apps {
namespace {

namespace fs = std::filesystem;

pid_t Spawn(const std::string& program, const SimJob& job) {
  fs::create_directories(job.out_dir);
  const std::string log = (fs::path(job.out_dir) / "log.txt").string();
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(program.c_str()));
  for (const auto& a : job.argv) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot start " + program);
  return pid;
}

// A bar redrawn in place for a person watching; one line per finished run for a log file.
void DrawProgress(std::size_t done, std::size_t total) {
  if (!StderrIsTerminal()) {
    if (done > 0) std::fprintf(stderr, "%zu/%zu runs done\n", done, total);
    return;
  }
  constexpr int kWidth = 30;
  const int filled = total == 0 ? kWidth : static_cast<int>(kWidth * done / total);
  std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu runs", filled, "##############################",
               kWidth - filled, "", done, total);
  if (done == total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

}  // namespace

std::string ExecutableDirectory() {
  std::error_code ec;
  return fs::read_symlink("/proc/self/exe", ec).parent_path().string();
}

bool WasInterrupted(const SimJobResult& result) {
  if (result.timed_out) return false;
  const int s = result.term_signal;
  return s == SIGTERM || s == SIGINT || s == SIGHUP || s == SIGKILL;
}

std::vector<SimJobResult> RunJobs(const std::string& program, const std::vector<SimJob>& jobs,
                                  int parallel, bool progress, double timeout_s,
                                  const JobDone& on_done) {
  using Clock = std::chrono::steady_clock;
  struct Running {
    // cppcheck-suppress unusedStructMember ; read through the map's structured bindings
    std::size_t job = 0;
    Clock::time_point started;
  };
  std::vector<SimJobResult> results(jobs.size());
  std::map<pid_t, Running> running;
  std::size_t next = 0, done = 0;
  if (progress) DrawProgress(0, jobs.size());
  while (done < jobs.size()) {
    while (next < jobs.size() && static_cast<int>(running.size()) < std::max(1, parallel)) {
      running[Spawn(program, jobs[next])] = {next, Clock::now()};
      ++next;
    }
    int status = 0;
    // Block when there is no deadline to watch; poll every few ms when there is.
    const pid_t pid = waitpid(-1, &status, timeout_s > 0.0 ? WNOHANG : 0);
    if (pid < 0) throw std::runtime_error("waitpid failed while running the matrix");
    if (pid == 0) {
      for (auto& [child, run] : running) {
        const double age_s = std::chrono::duration<double>(Clock::now() - run.started).count();
        if (age_s > timeout_s && !results[run.job].timed_out) {
          results[run.job].timed_out = true;
          kill(child, SIGKILL);
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      continue;
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    SimJobResult& result = results[it->second.job];
    result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    result.term_signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
    if (on_done) on_done(it->second.job, result);
    running.erase(it);
    ++done;
    if (progress) DrawProgress(done, jobs.size());
  }
  return results;
}

}  // namespace pantilt::apps
