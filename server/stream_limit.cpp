#include "stream_limit.h"

namespace pbgi::server {

StreamLimit::StreamLimit(int max_total, int max_per_client)
    : max_total_(max_total), max_per_client_(max_per_client) {}

std::shared_ptr<void> StreamLimit::acquire(const std::string& client, bool* per_client) {
    MutexLock lock(mutex_);
    *per_client = false;
    if (total_ >= max_total_) {
        ++totals_.refused_total;
        return nullptr;
    }
    int& mine = per_client_[client];
    if (mine >= max_per_client_) {
        *per_client = true;
        ++totals_.refused_per_client;
        return nullptr;
    }
    ++mine;
    ++total_;
    ++totals_.admitted;
    // The deleter gives the slot back when the last copy (the stream's provider) goes.
    return std::shared_ptr<void>(this, [client](StreamLimit* self) { self->release(client); });
}

void StreamLimit::release(const std::string& client) {
    MutexLock lock(mutex_);
    --total_;
    auto it = per_client_.find(client);
    if (it != per_client_.end() && --it->second <= 0) per_client_.erase(it);
}

StreamLimit::Totals StreamLimit::totals() {
    MutexLock lock(mutex_);
    return totals_;
}

int StreamLimit::open() {
    MutexLock lock(mutex_);
    return total_;
}

}  // namespace pbgi::server
