// libFuzzer target: a study file (runner/study.h) parsed, validated and its jobs counted up
// to a cap. Passes when the input is a study or InputError says why not; anything else (a
// crash, a sanitizer report, another exception, a hang) is a bug. The study is read as if
// it lay in a directory whose cases/ and ../cases/ are studies/cases, so that both
// `case: cases/paper.yaml` (studies/*.yaml) and `case: ../cases/paper.yaml` (studies/*/)
// name real case files.
#include "runner/study.h"

#include <cstdint>
#include <filesystem>
#include <string>

#include "runner/errors.h"

namespace {

// --max-jobs for the parser, and the cap of the walk: a valid study of millions of jobs
// would otherwise make one input run for minutes.
constexpr long long kMaxJobs = 10'000;

std::string study_path;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / "cyclo-fuzz-study";
  const fs::path cases = fs::path(CYCLO_SOURCE_DIR) / "studies" / "cases";
  fs::create_directories(root / "a");
  std::error_code ec;  // they exist from an earlier run
  fs::create_directory_symlink(cases, root / "cases", ec);
  fs::create_directory_symlink(cases, root / "a" / "cases", ec);
  study_path = (root / "a" / "study.yaml").string();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const cyclo::Study study = cyclo::parse_study(
        std::string(reinterpret_cast<const char*>(data), size), study_path, {}, kMaxJobs);
    cyclo::JobSequence jobs(study);
    cyclo::Job job;
    for (long long n = 0; n < kMaxJobs && jobs.next(job); ++n) {
    }
  } catch (const cyclo::InputError&) {
  }
  return 0;
}
