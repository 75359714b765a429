// Merging results databases: the shards of one study run on several machines, or different
// studies, into one file. Jobs are merged by id (the hash of their case), so merging the
// same input twice changes nothing. For one id a result (done, diverged) beats a failure,
// which beats pending; two different results are a conflict that only `prefer` settles.
#pragma once

#include <string>
#include <vector>

#include "db/results.h"

namespace cyclo {

// Which state of a job id to keep when both are equally good but differ.
enum class Prefer { none, existing, incoming };

struct MergeSummary {
  std::vector<std::string> refusals;  // why nothing was written; empty when merged
  long long studies_added = 0;
  long long jobs_added = 0;     // ids new to the output
  long long jobs_replaced = 0;  // stored ids that got a better (or preferred) state
  long long jobs_kept = 0;      // stored ids that the inputs had nothing better for
};

// Merges `inputs`, in order, into `out` (created when missing): an earlier input counts as
// existing for a later one. Everything is validated before anything is written, all in one
// transaction: on a refusal (a study defined differently, a study index linked to two
// jobs, two different results without `prefer`) nothing is written and no `out` is made.
// Inputs of schema 1 are read as they are; a schema-1 `out` is refused (cyclo migrate).
// Throws sql::Error naming the file at fault.
MergeSummary merge_databases(const std::string& out, const std::vector<std::string>& inputs,
                             Prefer prefer, const WriterDefinitions& writer);

}  // namespace cyclo
