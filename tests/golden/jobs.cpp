// golden_jobs GOLDEN: the jobs of the study that a golden file names (its "# study: FILE"
// line, relative to the golden file, as `cyclo repro --golden` reads it), as text for
// golden_engine: per job a line "job ID INDEX", its case (case_text.h) and an empty line.
#include <fmt/format.h>

#include <filesystem>

#include "runner/case_file.h"
#include "runner/repro.h"
#include "runner/study.h"
#include "tests/golden/case_text.h"

int main(int argc, char** argv) {
  using namespace cyclo;
  if (argc != 2) {
    fmt::print(stderr, "usage: golden_jobs GOLDEN\n");
    return 2;
  }
  try {
    const std::string golden = argv[1];
    std::string study_file;
    parse_golden(read_file(golden), golden, &study_file);
    const auto dir = std::filesystem::path(golden).parent_path();
    const Study study = load_study((dir / study_file).lexically_normal().string());
    JobSequence jobs(study);
    for (Job job; jobs.next(job);)
      fmt::print("job {} {}\n{}\n", job_hash(job.value), job.index, golden::case_text(job.value));
  } catch (const std::exception& e) {
    fmt::print(stderr, "golden_jobs: {}\n", e.what());
    return 2;
  }
  return 0;
}
