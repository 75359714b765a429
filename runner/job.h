// One job end to end: build the model of a resolved case, simulate it, and turn the
// outcome into the record the database stores. Shared by `run` and `repro`.
#pragma once

#include <atomic>
#include <chrono>
#include <optional>

#include "db/results.h"
#include "engine/case.h"
#include "runner/study.h"

namespace cyclo {

struct JobControl {
  const std::atomic<bool>* stop = nullptr;
  std::optional<std::chrono::seconds::rep> timeout_seconds;
  int thread = 0;
};

// Runs the job; never throws (an error becomes a failed result). Returns nullopt when the
// job was abandoned because `stop` was set.
std::optional<JobResult> execute_job(const std::string& id, const Case& c,
                                     const TimeseriesRequest& series, const JobControl& control);

// This process's provenance (build, host, threads).
Provenance current_provenance(int threads);
// What this cyclo registers in a database it writes: the engine's metric table and series
// fingerprint.
const WriterDefinitions& engine_definitions();
std::string host_name();
std::string utc_now();  // ISO 8601

}  // namespace cyclo
