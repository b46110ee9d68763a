#include "job_state.h"

namespace pbgi::server {
namespace {

constexpr JobState kStates[] = {JobState::Queued, JobState::Running, JobState::Completed,
                                JobState::Failed, JobState::Canceled};

}  // namespace

const char* state_name(JobState s) {
    switch (s) {
        case JobState::Queued:
            return "queued";
        case JobState::Running:
            return "running";
        case JobState::Completed:
            return "completed";
        case JobState::Failed:
            return "failed";
        case JobState::Canceled:
            return "canceled";
    }
    return "queued";
}

std::optional<JobState> parse_job_state(std::string_view name) {
    for (JobState s : kStates)
        if (name == state_name(s)) return s;
    return std::nullopt;
}

std::ostream& operator<<(std::ostream& os, JobState s) { return os << state_name(s); }

const char* job_state_names() { return "queued, running, completed, failed or canceled"; }

}  // namespace pbgi::server
