#pragma once
/// A job's state: where it is in its life, stored by name ("queued") and shown by name in the API.
#include <optional>
#include <ostream>
#include <string>
#include <string_view>

namespace pbgi::server {

enum class JobState { Queued, Running, Completed, Failed, Canceled };

/// True once a job has ended (completed, failed or canceled): it will not run again.
constexpr bool is_finished(JobState s) {
    return s == JobState::Completed || s == JobState::Failed || s == JobState::Canceled;
}

/// The state's name: "queued", "running", "completed", "failed", "canceled".
const char* state_name(JobState s);

/// The state named `name`, or nullopt for any other text.
std::optional<JobState> parse_job_state(std::string_view name);

/// Writes the state's name (logs, test messages).
std::ostream& operator<<(std::ostream& os, JobState s);

/// "queued, running, completed, failed or canceled", for error messages.
const char* job_state_names();

}  // namespace pbgi::server
