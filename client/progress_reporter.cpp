// Progress on stderr: a terminal line rewritten in place, or JSON lines for wrappers.
#include "progress_reporter.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

namespace pbgi {
namespace {

// At most this often: a render reports every tile, hundreds a second on small tiles.
constexpr double kLineIntervalMs = 100.0, kJsonIntervalMs = 500.0;

// Milliseconds are enough for a progress report; shorter JSON lines.
double round_ms(double s) { return std::round(s * 1e3) / 1e3; }

std::string seconds(double s) {
    char buf[32];
    if (s < 60.0)
        std::snprintf(buf, sizeof buf, "%.1f s", s);
    else
        std::snprintf(buf, sizeof buf, "%d:%02d", int(s) / 60, int(s) % 60);
    return buf;
}

}  // namespace

ProgressReporter::ProgressReporter(ProgressMode mode, std::FILE* out) : out_(out) {
    if (mode == ProgressMode::Json)
        style_ = Style::Json;
    else if (mode == ProgressMode::Auto && ::isatty(::fileno(out)))
        style_ = Style::Line;
    else
        style_ = Style::None;
}

void ProgressReporter::phase(const std::string& name) {
    if (style_ == Style::None) return;
    std::lock_guard<std::mutex> lock(mutex_);
    phase_ = name;
    fraction_ = 0.0;
    phase_timer_ = Timer();
    print(true);
}

void ProgressReporter::fraction(double done) {
    if (style_ == Style::None) return;
    std::lock_guard<std::mutex> lock(mutex_);
    // Parallel chunks report out of order: keep the highest, so progress never goes back.
    if (!(done > fraction_)) return;
    fraction_ = std::min(done, 1.0);
    print(fraction_ >= 1.0);
}

void ProgressReporter::job(const std::string& phase, double overall) {
    if (style_ == Style::None) return;
    std::lock_guard<std::mutex> lock(mutex_);
    overall_ = true;
    const bool changed = phase != phase_;
    if (changed) {
        phase_ = phase;
        phase_timer_ = Timer();
    }
    fraction_ = std::clamp(std::max(overall, fraction_), 0.0, 1.0);  // never goes back
    print(changed);
}

void ProgressReporter::finish() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (line_open_) std::fputc('\n', out_);
    line_open_ = false;
    std::fflush(out_);
}

void ProgressReporter::print(bool force) {
    const double now = total_.ms();
    if (!force &&
        now - last_print_ms_ < (style_ == Style::Json ? kJsonIntervalMs : kLineIntervalMs))
        return;
    last_print_ms_ = now;
    const double elapsed = now * 1e-3, in_phase = phase_timer_.ms() * 1e-3;
    // Linear in the phase's fraction: the phases report work items of similar cost.
    const double base = overall_ ? elapsed : in_phase;
    const double remaining = fraction_ > 0.0 ? base * (1.0 - fraction_) / fraction_ : std::nan("");
    if (style_ == Style::Json) {
        nlohmann::json j = {{"phase", phase_},
                            {"fraction", std::round(fraction_ * 1e4) / 1e4},
                            {"elapsed_s", round_ms(elapsed)},
                            {"phase_elapsed_s", round_ms(in_phase)},
                            {"remaining_s", nullptr}};
        if (std::isfinite(remaining)) j["remaining_s"] = round_ms(remaining);
        std::fprintf(out_, "%s\n", j.dump().c_str());
    } else {
        std::string rest = std::isfinite(remaining) ? seconds(remaining) : "-";
        // \r and erase-line: the line is rewritten in place, never scrolled.
        std::fprintf(out_, "\r\033[K%-12s %3d%%  elapsed %s  remaining %s", phase_.c_str(),
                     int(fraction_ * 100.0), seconds(elapsed).c_str(), rest.c_str());
        line_open_ = true;
    }
    std::fflush(out_);
}

}  // namespace pbgi
