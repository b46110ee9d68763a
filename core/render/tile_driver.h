#pragma once
/// The one tile loop of both integrators (PBGI and the path tracer): the image cut into square
/// tiles, run in parallel, with cancellation polled before each tile and progress after it.
#include <algorithm>
#include <atomic>
#include <cstdint>

#include "util/parallel.h"
#include "util/progress.h"

namespace pbgi {

/// One tile: pixels [x0, x1) x [y0, y1); `index` numbers tiles row-major.
struct Tile {
    int64_t index;
    int x0, y0, x1, y1;
};

/// A width x height image cut into size x size tiles (the last row and column may be smaller).
struct TileGrid {
    int width, height, size;
    int tiles_x() const { return (width + size - 1) / size; }
    int tiles_y() const { return (height + size - 1) / size; }
    int64_t count() const { return int64_t(tiles_x()) * tiles_y(); }
    Tile tile(int64_t index) const {
        const int x0 = int(index % tiles_x()) * size, y0 = int(index / tiles_x()) * size;
        return Tile{index, x0, y0, std::min(x0 + size, width), std::min(y0 + size, height)};
    }
};

/// The tiles one thread runs, as a range: dereferencing checks for cancellation (throws
/// Canceled), stepping past a tile reports the fraction of all tiles done.
class TileRange {
  public:
    class iterator {
      public:
        Tile operator*() const {
            check_canceled(range_->progress_);
            return range_->grid_.tile(index_);
        }
        iterator& operator++() {
            const int64_t done = ++*range_->done_;
            if (range_->progress_)
                range_->progress_->fraction(double(done) / double(range_->grid_.count()));
            ++index_;
            return *this;
        }
        bool operator!=(const iterator& o) const { return index_ != o.index_; }

      private:
        friend class TileRange;
        iterator(const TileRange* range, int64_t index) : range_(range), index_(index) {}
        const TileRange* range_;
        int64_t index_;
    };
    TileRange(const TileGrid& grid, int64_t begin, int64_t end, Progress* progress,
              std::atomic<int64_t>* done)
        : grid_(grid), begin_(begin), end_(end), progress_(progress), done_(done) {}
    iterator begin() const { return iterator(this, begin_); }
    iterator end() const { return iterator(this, end_); }

  private:
    const TileGrid& grid_;
    int64_t begin_, end_;
    Progress* progress_;
    std::atomic<int64_t>* done_;
};

/// Runs body(TileRange) on disjoint ranges of the grid's tiles, in parallel (util/parallel.h).
/// State the body builds before its loop over the range (a gatherer, scratch) is per thread;
/// what a tile writes must go by tile or pixel index, so the image is the same for any thread
/// count.
template <class Body>
void for_each_tile(const TileGrid& grid, Progress* progress, Body body) {
    std::atomic<int64_t> done{0};
    parallel_for(grid.count(), 1,
                 [&](int64_t b, int64_t e) { body(TileRange(grid, b, e, progress, &done)); });
}

}  // namespace pbgi
