// The statistics view s_<study> of a study with members (solver.perturbation among its
// swept keys, MODEL.md §10): one row per design point, plain SQL over the study's view
// v_<study> and the table student_t, readable by any SQLite client (3.35 or newer, with
// its built-in sqrt). Used by db/schema.cpp when it writes a study's view.
#pragma once

#include <string>
#include <vector>

namespace cyclo {

namespace sql {
class Connection;
}

std::string statistics_view_name(const std::string& study);

// Makes s_<study> over v_<study> (or drops it when the study has no members): `swept` are
// the study's swept keys, `metrics` the metric columns of its view.
void refresh_statistics_view(sql::Connection& db, const std::string& study,
                             const std::vector<std::string>& swept,
                             const std::vector<std::string>& metrics);

// The SQL text of s_<study> (for the README and the tests).
std::string statistics_view_sql(const std::string& study, const std::vector<std::string>& swept,
                                const std::vector<std::string>& metrics);

}  // namespace cyclo
