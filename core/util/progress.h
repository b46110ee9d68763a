#pragma once
/// Long work reports progress and polls for cancellation through this small interface, so the
/// host (CLI, daemon) drives it without core knowing about threads or HTTP.
#include <atomic>
#include <string>

#include "util/error.h"

namespace pbgi {

/// Progress sink and cancel token for one render. Thread-safe.
class Progress {
  public:
    virtual ~Progress() = default;
    /// Called when a phase starts ("loading", "baking", "gathering", "encoding").
    virtual void phase(const std::string& name) { (void)name; }
    /// Fraction done of the current phase, in [0, 1].
    virtual void fraction(double done) { (void)done; }
    /// Requests cancellation; work notices within a tile.
    void cancel() { canceled_.store(true); }
    bool canceled() const { return canceled_.load(std::memory_order_relaxed); }
    /// Throws Canceled if cancellation was requested.
    void check() const {
        if (canceled()) throw Canceled();
    }

  private:
    std::atomic<bool> canceled_{false};
};

/// Calls p->check() when p is set.
inline void check_canceled(const Progress* p) {
    if (p) p->check();
}

}  // namespace pbgi
