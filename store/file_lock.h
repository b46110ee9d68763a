#pragma once
/// An exclusive lock between processes on one machine or on a shared folder: flock(2) on a lock
/// file, released when the holder closes it or dies (kill -9 included), so no stale lock survives
/// a crash.
#include <memory>
#include <string>

#include "util/progress.h"

namespace pbgi::server {

/// Holds an flock on a file until destroyed.
class FileLock {
  public:
    /// Blocks until the lock on `path` (created 0600 when missing) is ours, polling `progress`
    /// for cancellation every 50 ms. Throws OutputError when the file cannot be opened,
    /// Canceled.
    FileLock(const std::string& path, Progress* progress);
    ~FileLock();
    FileLock(const FileLock&) = delete;
    FileLock& operator=(const FileLock&) = delete;
    /// True when another holder had it first (we waited).
    bool waited() const { return waited_; }

  private:
    int fd_ = -1;
    bool waited_ = false;
};

/// Keeps one bake of a cloud key at a time across processes; what it returns releases the lock
/// when destroyed. The daemon's CloudCache takes one before baking (file locks for a shared
/// folder, a PostgreSQL advisory lock in a cluster).
class BakeLock {
  public:
    virtual ~BakeLock() = default;
    /// Blocks until this process may bake `key`; polls `progress` for cancellation.
    virtual std::shared_ptr<void> acquire(const std::string& key, Progress* progress) = 0;
    /// Called after this process baked `key` (the cluster records it); under the lock.
    virtual void baked(const std::string& key, size_t bytes, double bake_ms) {
        (void)key, (void)bytes, (void)bake_ms;
    }
};

/// BakeLock over `<dir>/<key>.lock` files.
class FileBakeLock : public BakeLock {
  public:
    explicit FileBakeLock(std::string dir) : dir_(std::move(dir)) {}
    std::shared_ptr<void> acquire(const std::string& key, Progress* progress) override;

  private:
    std::string dir_;
};

}  // namespace pbgi::server
