// cyclo expand STUDY [--limit K] [--set K=V]...: the jobs a study expands to.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "runner/commands.h"
#include "runner/case_file.h"
#include "runner/study.h"

namespace cyclo {

namespace {

struct ExpandArgs {
  std::string study;
  std::vector<std::string> sets;
  long long limit = 20;
  long long max_jobs = 1'000'000;
};

// A boundary study's jobs are decided as it runs: its design points, and the bound.
int expand_boundary(const Study& s, const ExpandArgs& a) {
  const BoundarySpec& b = *s.boundary;
  const std::string key = case_keys()[static_cast<size_t>(b.key)];
  std::vector<std::string> others;
  // The members' solver.perturbation is no property of a design point.
  const std::string members_key = b.members > 1 ? "solver.perturbation" : "";
  for (const auto& k : s.swept_names())
    if (k != key && k != members_key) others.push_back(k);
  std::string table = fmt::format("{:>8}", "point");
  for (const auto& k : others) table += fmt::format("  {}", k);
  table += "\n";
  JobSequence seq(s);
  Job job;
  long long n = 0;
  while (seq.next(job)) {
    if (n++ >= a.limit) continue;
    table += fmt::format("{:>8}", job.index);
    for (const auto& [k, value] : job_parameters(s, job.value))
      if (k != key && k != members_key) table += fmt::format("  {:>{}}", value, k.size());
    table += "\n";
  }
  fmt::print(
      "study {}: {} design points, each searched along {} in [{}, {}] ({} scale, tol {}): "
      "at most {} evaluations each{}, at most {} jobs in all, decided as the run goes\n{}",
      s.name, n, key, b.low, b.high, b.log ? "log" : "linear", b.tol, b.max_evaluations(),
      b.members > 1 ? fmt::format(" of {} members (majority)", b.members) : "", n * b.max_jobs(),
      table);
  if (n > a.limit) fmt::print("... {} more (--limit)\n", n - a.limit);
  return 0;
}

int run_expand(const ExpandArgs& a) {
  const Study s = load_study(a.study, a.sets, a.max_jobs);
  if (s.boundary) return expand_boundary(s, a);
  const auto swept = s.swept_names();
  const bool ensemble = s.ensemble.members > 0;
  // In an ensemble, the design point and its member (solver.perturbation) of every job.
  std::string table = fmt::format("{:>8}  {:<16}{}", "index", "job", ensemble ? "     point" : "");
  for (const auto& k : swept) table += fmt::format("  {}", k);
  table += "\n";
  JobSequence seq(s);
  Job job;
  long long n = 0, points = 0;
  while (seq.next(job)) {
    points = job.point + 1;
    if (n++ >= a.limit) continue;
    table += fmt::format("{:>8}  {:<16}", job.index, job_hash(job.value).substr(0, 16));
    if (ensemble) table += fmt::format("  {:>8}", job.point);
    for (const auto& [key, value] : job_parameters(s, job.value))
      table += fmt::format("  {:>{}}", value, key.size());
    table += "\n";
  }
  fmt::print("study {}: {} jobs", s.name, n);
  if (ensemble)
    fmt::print(" ({} design points x {} members, solver.perturbation {}..{})", points,
               s.ensemble.members, s.ensemble.first, s.ensemble.first + s.ensemble.members - 1);
  if (seq.repeats() > 0)
    fmt::print(" ({} sweep entries, {} of them repeat another job)", s.raw_size(), seq.repeats());
  fmt::print("; swept: {}\n{}", fmt::join(swept, ", "), table);
  if (n > a.limit) fmt::print("... {} more (--limit)\n", n - a.limit);
  return 0;
}

}  // namespace

void setup_expand(CLI::App& sub, Action& action) {
  auto a = std::make_shared<ExpandArgs>();
  sub.add_option("study", a->study, "Study file (YAML), e.g. studies/demo.yaml")->required();
  sub.add_option("--limit", a->limit, "How many jobs to list (default 20)")
      ->check(integer_in(0, 1'000'000'000));
  sub.add_option("--set", a->sets, "Override a case value for every job: KEY=VALUE")
      ->type_name("KEY=VALUE");
  sub.add_option("--max-jobs", a->max_jobs, "Refuse studies with more jobs (default 1000000)")
      ->check(integer_in(1, 1'000'000'000'000));
  sub.footer("Prints the job count and the first jobs with their ids and swept values; runs nothing.");
  sub.callback([&action, a] { action = [a] { return run_expand(*a); }; });
}

}  // namespace cyclo
