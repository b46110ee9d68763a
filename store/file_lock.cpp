#include "file_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

namespace pbgi::server {

FileLock::FileLock(const std::string& path, Progress* progress) {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0600);
    if (fd_ < 0) throw OutputError(path, std::string("cannot open lock file: ") + strerror(errno));
    // Non-blocking tries, so a canceled job stops waiting for another process's bake.
    while (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
        if (errno != EWOULDBLOCK && errno != EINTR) {
            const int e = errno;
            ::close(fd_);
            throw OutputError(path, std::string("cannot lock: ") + strerror(e));
        }
        waited_ = true;
        if (progress && progress->canceled()) {
            ::close(fd_);
            throw Canceled();
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
}

FileLock::~FileLock() {
    if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases the flock
}

std::shared_ptr<void> FileBakeLock::acquire(const std::string& key, Progress* progress) {
    return std::make_shared<FileLock>(dir_ + "/" + key + ".lock", progress);
}

}  // namespace pbgi::server
