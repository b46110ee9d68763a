#pragma once
/// Where a job's output files live. Alone (SQLite), `outputs/<job>.<format>` in the data folder,
/// as always. In a cluster (`--queue`), content-addressed: `outputs/<sha256>.<format>` in the
/// shared folder, written once and shared by every job with the same image; the database counts
/// each file's jobs (Database::hold_output) and a file goes with the last of them.
#include <string>

#include "config.h"
#include "database.h"

namespace pbgi::server {

/// The file of `row`'s output `format` (png or exr): the name its record gives, else the job id's.
std::string output_path(const Config& config, const JobRow& row, const std::string& format);

/// Stores the encoded output `format` of job `job` and returns the record's extra fields
/// ({"file": name} when content-addressed, else {}). Throws on a write error.
Json store_output(const Config& config, Database& db, const std::string& job,
                  const std::string& format, const std::vector<unsigned char>& bytes,
                  const std::string& sha256);

/// Removes job `id`'s output files: its own names, and the shared files no other job uses.
void remove_outputs(const Config& config, Database& db, const std::string& id);

}  // namespace pbgi::server
