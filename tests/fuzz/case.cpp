// libFuzzer target: a case file with --set arguments (runner/case_file.h), read as
// `cyclo simulate CASE --set ...` reads them, then its canonical JSON and job id. The input
// is the case file's text; each line that starts with "--set " is taken out of it and given
// as one --set argument (the rest of the line). Passes when the input is a case or
// InputError says why not; anything else is a bug.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "runner/case_file.h"
#include "runner/errors.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  std::string text;
  std::vector<std::string> sets;
  for (size_t start = 0; start < input.size();) {
    const size_t end = std::min(input.find('\n', start), input.size());
    const std::string_view line = input.substr(start, end - start);
    if (line.starts_with("--set "))
      sets.emplace_back(line.substr(6));
    else
      text.append(line).append(end < input.size() ? "\n" : "");
    start = end + 1;
  }
  try {
    cyclo::CaseBuilder b;
    b.apply_text(text, "fuzz.yaml");
    for (const auto& s : sets) b.set_argument(s);
    const cyclo::Case& c = b.check();
    cyclo::job_hash(c);
  } catch (const cyclo::InputError&) {
  }
  return 0;
}
