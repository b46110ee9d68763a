#include "process_metrics.h"

#include <dirent.h>
#include <sys/resource.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

namespace pbgi::server {

namespace {

// Seconds since the epoch at boot (/proc/stat's btime): /proc/self/stat counts from boot.
double boot_time_seconds() {
    std::ifstream f("/proc/stat");
    std::string key;
    double value = 0;
    while (f >> key) {
        if (key == "btime" && f >> value) return value;
        f.ignore(1 << 20, '\n');
    }
    return -1;
}

double count_open_fds() {
    DIR* d = ::opendir("/proc/self/fd");
    if (!d) return -1;
    double n = 0;
    while (const dirent* e = ::readdir(d))
        if (e->d_name[0] != '.') ++n;
    ::closedir(d);
    return n - 1;  // the folder's own descriptor, open while we count
}

}  // namespace

ProcessStats read_process_stats() {
    ProcessStats s;
    std::ifstream f("/proc/self/stat");
    std::string line;
    if (std::getline(f, line)) {
        // The command name (field 2) is in parentheses and may hold spaces: parse after it.
        const size_t close = line.rfind(')');
        if (close != std::string::npos) {
            std::istringstream in(line.substr(close + 2));
            // Fields 3.. of proc(5): state ppid pgrp session tty tpgid flags minflt cminflt
            // majflt cmajflt utime stime cutime cstime priority nice threads itrealvalue
            // starttime vsize rss.
            std::string field[22];
            for (auto& x : field) in >> x;
            if (in) {
                const double tick = double(::sysconf(_SC_CLK_TCK));
                const double page = double(::sysconf(_SC_PAGESIZE));
                s.cpu_seconds = (std::stod(field[11]) + std::stod(field[12])) / tick;
                const double boot = boot_time_seconds();
                if (boot >= 0) s.start_time_seconds = boot + std::stod(field[19]) / tick;
                s.virtual_bytes = std::stod(field[20]);
                s.resident_bytes = std::stod(field[21]) * page;
            }
        }
    }
    s.open_fds = count_open_fds();
    rlimit rl{};
    if (::getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY)
        s.max_fds = double(rl.rlim_cur);
    return s;
}

std::string process_metrics_text(const ProcessStats& s) {
    std::ostringstream o;
    o.precision(15);
    auto family = [&](const char* name, const char* type, const char* help, double v) {
        if (v < 0) return;
        o << "# HELP " << name << " " << help << "\n# TYPE " << name << " " << type << "\n"
          << name << " " << v << "\n";
    };
    family("process_cpu_seconds_total", "counter",
           "Total user and system CPU time spent in seconds.", s.cpu_seconds);
    family("process_resident_memory_bytes", "gauge", "Resident memory size in bytes.",
           s.resident_bytes);
    family("process_virtual_memory_bytes", "gauge", "Virtual memory size in bytes.",
           s.virtual_bytes);
    family("process_open_fds", "gauge", "Number of open file descriptors.", s.open_fds);
    family("process_max_fds", "gauge", "Maximum number of open file descriptors.", s.max_fds);
    family("process_start_time_seconds", "gauge",
           "Start time of the process since unix epoch in seconds.", s.start_time_seconds);
    return o.str();
}

}  // namespace pbgi::server
