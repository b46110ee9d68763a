#pragma once
/// Progress of a command on stderr, fed by core's Progress interface (util/progress.h): one
/// rewritten line on a terminal (phase, fraction, elapsed, remaining), one JSON object per line
/// with --progress=json, nothing with --quiet or when stderr is not a terminal.
#include <cstdio>
#include <mutex>
#include <string>

#include "render_options.h"
#include "util/progress.h"
#include "util/timer.h"

namespace pbgi {

/// A Progress sink that prints. Thread-safe: worker threads report fractions.
class ProgressReporter final : public Progress {
  public:
    /// `out` is stderr except in tests; Auto prints only when `out` is a terminal.
    explicit ProgressReporter(ProgressMode mode, std::FILE* out = stderr);
    void phase(const std::string& name) override;
    void fraction(double done) override;
    /// A daemon job's state: `overall` is the job's progress across its phases, so the remaining
    /// time is estimated from the time since this reporter started, not since the phase did.
    void job(const std::string& phase, double overall);
    /// Ends the terminal line, so what is printed next starts on its own line.
    void finish();
    /// Whether anything is printed at all.
    bool active() const { return style_ != Style::None; }

  private:
    enum class Style { None, Line, Json };
    void print(bool force);  // with mutex_ held

    Style style_;
    std::FILE* out_;
    std::mutex mutex_;
    Timer total_, phase_timer_;
    std::string phase_;
    double fraction_ = 0.0;
    double last_print_ms_ = -1e9;
    bool line_open_ = false;
    bool overall_ = false;  // fractions are the whole job's (job()), not the phase's
};

}  // namespace pbgi
