// EXR through OpenEXR's C++ library: the writer builds a scanline ZIP file in memory (write_image
// makes it atomic on disk), the reader takes whatever another tool wrote (Cycles: RGBA, ZIP,
// float; anything flat and single-part) and keeps only R, G and B.
#include "image/exr_codec.h"

#include <Imath/half.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIO.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfThreading.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>

#include "util/error.h"
#include "util/parallel.h"

namespace pbgi {
namespace {

// OpenEXR writes through an OStream; this one appends to (and seeks within) a byte vector.
class VectorOStream final : public Imf::OStream {
  public:
    explicit VectorOStream(std::vector<unsigned char>& bytes)
        : Imf::OStream("memory.exr"), bytes_(bytes) {}
    void write(const char c[], int n) override {
        const size_t end = pos_ + size_t(n);
        if (end > bytes_.size()) bytes_.resize(end);
        std::memcpy(bytes_.data() + pos_, c, size_t(n));
        pos_ = end;
    }
    uint64_t tellp() override { return pos_; }
    void seekp(uint64_t pos) override { pos_ = size_t(pos); }

  private:
    std::vector<unsigned char>& bytes_;
    size_t pos_ = 0;
};

// OpenEXR compresses blocks of 16 lines on its global pool (as it did under OIIO). The pool is
// sized once to the machine; each file uses at most the caller's parallel_for limit, so
// `--threads 1` compresses on the calling thread and starts no pool at all. The blocks are
// written in order: the bytes are the same for any thread count.
int exr_threads() {
    const int threads = max_threads();
    if (threads <= 1) return 0;
    static std::once_flag sized;
    std::call_once(sized, [] {
        Imf::setGlobalThreadCount(int(std::max(1u, std::thread::hardware_concurrency())));
    });
    return std::min(threads, Imf::globalThreadCount());
}

// glm is column-major with column vectors, Imath row-major with row vectors: element [i][j] of
// one is element [i][j] of the other's transpose, which is the same matrix.
Imath::M44f imath_matrix(const Mat4& m) {
    Imath::M44f out;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) out[i][j] = m[i][j];
    return out;
}

// The attributes pbrt-v4 writes (worldToCamera, worldToNDC, samplesPerPixel,
// renderTimeSeconds; the first two are OpenEXR standard attributes), then the strings.
void add_metadata(Imf::Header& header, const ImageMetadata& m) {
    if (m.has_camera) {
        header.insert("worldToCamera", Imf::M44fAttribute(imath_matrix(m.world_to_camera)));
        header.insert("worldToNDC", Imf::M44fAttribute(imath_matrix(m.world_to_ndc)));
    }
    if (m.samples_per_pixel > 0)
        header.insert("samplesPerPixel", Imf::IntAttribute(m.samples_per_pixel));
    if (m.render_time_seconds >= 0.0)
        header.insert("renderTimeSeconds", Imf::FloatAttribute(float(m.render_time_seconds)));
    for (const auto& [name, value] : m.strings) header.insert(name, Imf::StringAttribute(value));
}

}  // namespace

std::vector<unsigned char> encode_exr(const InterleavedPixels& pixels, bool half,
                                      const std::string& target) {
    const size_t nc = pixels.names.size();
    // OpenEXR's writers take slices of the channel's own type, so halves are converted here, with
    // Imath's round to nearest even (what OIIO used: the pixels stay bit-identical).
    std::vector<Imath::half> halves(half ? pixels.values.size() : 0);
    for (size_t i = 0; i < halves.size(); ++i) halves[i] = Imath::half(pixels.values[i]);
    const Imf::PixelType type = half ? Imf::HALF : Imf::FLOAT;
    const size_t x_stride = (half ? sizeof(Imath::half) : sizeof(float)) * nc,
                 y_stride = x_stride * size_t(pixels.width);
    char* base = half ? reinterpret_cast<char*>(halves.data())
                      : reinterpret_cast<char*>(const_cast<float*>(pixels.values.data()));
    std::vector<unsigned char> bytes;
    try {
        Imf::Header header(pixels.width, pixels.height);
        header.compression() = Imf::ZIP_COMPRESSION;
        add_metadata(header, pixels.metadata);
        Imf::FrameBuffer frame;
        for (size_t k = 0; k < nc; ++k) {
            header.channels().insert(pixels.names[k], Imf::Channel(type));
            frame.insert(pixels.names[k],
                         Imf::Slice(type, base + k * (x_stride / nc), x_stride, y_stride));
        }
        VectorOStream stream(bytes);
        Imf::OutputFile file(stream, header, exr_threads());
        file.setFrameBuffer(frame);
        file.writePixels(pixels.height);
    } catch (const std::exception& e) {
        throw OutputError(target, std::string("EXR write failed: ") + e.what());
    }
    return bytes;
}

Image decode_exr_file(const std::string& path) {
    std::unique_ptr<Imf::InputFile> file;
    try {
        file = std::make_unique<Imf::InputFile>(path.c_str(), 0);
    } catch (const std::exception& e) {
        throw OutputError(path, std::string("cannot read: ") + e.what());
    }
    const Imath::Box2i window = file->header().dataWindow();
    const int64_t w = int64_t(window.max.x) - window.min.x + 1,
                  h = int64_t(window.max.y) - window.min.y + 1;
    const char* names[3] = {"R", "G", "B"};
    bool rgb = true;
    for (const char* name : names) {
        const Imf::Channel* c = file->header().channels().findChannel(name);
        rgb = rgb && c && c->xSampling == 1 && c->ySampling == 1;
    }
    if (w <= 0 || h <= 0 || w > 65536 || h > 65536 || !rgb)
        throw OutputError(path, "not an RGB image of sane size");
    Image img(static_cast<int>(w), static_cast<int>(h));
    // Slice::Make offsets the base pointer by the data window's origin without overflowing.
    Imf::FrameBuffer frame;
    for (int c = 0; c < 3; ++c)
        frame.insert(names[c], Imf::Slice::Make(Imf::FLOAT, &img.pixels[0][c], window,
                                                sizeof(Color), sizeof(Color) * size_t(w)));
    try {
        file->setFrameBuffer(frame);
        file->readPixels(window.min.y, window.max.y);
    } catch (const std::exception& e) {
        throw OutputError(path, std::string("read failed: ") + e.what());
    }
    return img;
}

}  // namespace pbgi
