#pragma once
/// Clang's thread-safety analysis (-Wthread-safety): the attribute macros, and a mutex and scoped
/// lock it understands. Under other compilers the macros are empty and Mutex is a std::mutex.
/// The check (compiles the daemon's sources only, no core, nothing linked):
///   cmake -S . -B build-tsa -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Debug
///         -DPBGI_BUILD_TESTS=OFF -DPBGI_THREAD_SAFETY_ANALYSIS=ON
///   cmake --build build-tsa --target pbgid_thread_safety
/// Condition-variable waits go through MutexLock::native() in explicit loops, so the predicate
/// is read where the analysis knows the lock is held (a predicate lambda would not be checked).
///
/// Lock order of the daemon (a thread holding one may take only those after it):
///   Scheduler::stop_mutex_ -> Scheduler::submit_mutex_ -> Scheduler::mutex_
///   -> JobProgress::mutex_ -> Database::mutex_ (SceneStore, CloudCache and StreamLimit locks are
///   leaves: nothing else is taken while one is held, except CloudCache::disk_mutex_ ->
///   CloudCache::mutex_).
#include <condition_variable>
#include <mutex>

#if defined(__clang__)
#define PBGI_TSA(x) __attribute__((x))
#else
#define PBGI_TSA(x)
#endif

#define PBGI_CAPABILITY(name) PBGI_TSA(capability(name))
#define PBGI_SCOPED_CAPABILITY PBGI_TSA(scoped_lockable)
#define PBGI_GUARDED_BY(m) PBGI_TSA(guarded_by(m))
#define PBGI_PT_GUARDED_BY(m) PBGI_TSA(pt_guarded_by(m))
#define PBGI_REQUIRES(...) PBGI_TSA(requires_capability(__VA_ARGS__))
#define PBGI_EXCLUDES(...) PBGI_TSA(locks_excluded(__VA_ARGS__))
#define PBGI_ACQUIRE(...) PBGI_TSA(acquire_capability(__VA_ARGS__))
#define PBGI_RELEASE(...) PBGI_TSA(release_capability(__VA_ARGS__))
#define PBGI_ACQUIRED_BEFORE(...) PBGI_TSA(acquired_before(__VA_ARGS__))
#define PBGI_ACQUIRED_AFTER(...) PBGI_TSA(acquired_after(__VA_ARGS__))
#define PBGI_RETURN_CAPABILITY(x) PBGI_TSA(lock_returned(x))
#define PBGI_NO_THREAD_SAFETY_ANALYSIS PBGI_TSA(no_thread_safety_analysis)

namespace pbgi::server {

/// A std::mutex the analysis can follow.
class PBGI_CAPABILITY("mutex") Mutex {
  public:
    void lock() PBGI_ACQUIRE() { m_.lock(); }
    void unlock() PBGI_RELEASE() { m_.unlock(); }
    /// The std::mutex, for a MutexLock's condition-variable waits.
    std::mutex& native() { return m_; }

  private:
    std::mutex m_;
};

/// Holds a Mutex for its scope (unlock() and lock() to let go of it for a while).
class PBGI_SCOPED_CAPABILITY MutexLock {
  public:
    explicit MutexLock(Mutex& m) PBGI_ACQUIRE(m) : lock_(m.native()) {}
    ~MutexLock() PBGI_RELEASE() {}
    void lock() PBGI_ACQUIRE() { lock_.lock(); }
    void unlock() PBGI_RELEASE() { lock_.unlock(); }
    /// For std::condition_variable::wait*(): the wait lets go of the mutex and takes it back
    /// before returning, so it is held again wherever the analysis looks.
    std::unique_lock<std::mutex>& native() { return lock_; }

  private:
    std::unique_lock<std::mutex> lock_;
};

}  // namespace pbgi::server
