// Thread CPU time of every MUMPS call a program makes, by phase, printed to stderr at exit.
// An LD_PRELOAD shim (nothing links it), for seeing where Ipopt's linear algebra goes:
//   LD_PRELOAD=build/lib/libmumps_call_timer.so build/bin/follow_sim --scenario paper-circle ...
// It forwards every call to the real dmumps_c; Ipopt's timing statistics round to 1 ms per
// solve, which hides sub-millisecond phases.
#include <dlfcn.h>

#include <cstdio>
#include <ctime>

#include <dmumps_c.h>

namespace {

// MUMPS JOB codes: -1 init, -2 end, 1 analysis, 2 factorization, 3 solve.
struct Phase {
  const char* name;
  int job;
  double cpu_s = 0.0;
  long calls = 0;
  long dimension_sum = 0;
};

Phase phases[] = {{"analysis", 1}, {"factorization", 2}, {"solve", 3}};
double flops_sum = 0.0;
double factor_entries_sum = 0.0;

double ThreadCpu_s() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct Report {
  ~Report() {
    for (const Phase& p : phases) {
      if (p.calls == 0) continue;
      std::fprintf(stderr, "mumps %-13s calls %7ld  total %8.3f s  mean %8.1f us  dimension %ld\n",
                   p.name, p.calls, p.cpu_s, 1e6 * p.cpu_s / p.calls, p.dimension_sum / p.calls);
    }
    if (phases[1].calls > 0) {
      std::fprintf(stderr, "mumps per factorization: %.0f flops, %.0f factor entries\n",
                   flops_sum / phases[1].calls, factor_entries_sum / phases[1].calls);
    }
  }
} report;

}  // namespace

extern "C" void dmumps_c(DMUMPS_STRUC_C* id) {
  using Real = void (*)(DMUMPS_STRUC_C*);
  static const Real real = reinterpret_cast<Real>(dlsym(RTLD_NEXT, "dmumps_c"));
  const int job = id->job;
  const double start = ThreadCpu_s();
  real(id);
  const double spent = ThreadCpu_s() - start;
  for (Phase& p : phases) {
    if (p.job != job) continue;
    p.cpu_s += spent;
    ++p.calls;
    p.dimension_sum += id->n;
  }
  if (job == 2) {
    flops_sum += id->rinfog[2];                                  // RINFOG(3)
    factor_entries_sum += static_cast<double>(id->infog[28]);  // INFOG(29)
  }
}
