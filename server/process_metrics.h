#pragma once
/// The process's own figures under Prometheus' standard `process_*` names (as client_golang's
/// process collector writes them), read from /proc/self on each scrape.
#include <cstdint>
#include <string>

namespace pbgi::server {

/// One reading of /proc/self and the fd limit; a figure that cannot be read is -1.
struct ProcessStats {
    double cpu_seconds = -1;         ///< user + system CPU time
    double resident_bytes = -1;      ///< RSS
    double virtual_bytes = -1;       ///< address space
    double open_fds = -1;            ///< entries of /proc/self/fd
    double max_fds = -1;             ///< soft RLIMIT_NOFILE
    double start_time_seconds = -1;  ///< Unix time the process started
};

/// Reads the current figures (a few small /proc reads: cheap enough for every scrape).
ProcessStats read_process_stats();

/// The figures as Prometheus text (HELP, TYPE, sample); unreadable ones are left out.
std::string process_metrics_text(const ProcessStats& s);

}  // namespace pbgi::server
