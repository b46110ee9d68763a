#include "cloud_file.h"

#include <cmath>
#include <cstring>

#include "util.h"

namespace pbgi::server {
namespace {

constexpr char kMagic[8] = {'P', 'B', 'G', 'I', 'C', 'L', 'D', '\0'};
constexpr size_t kHeaderBytes = 8 + 4 + 4 + 8 + 8;
static_assert(sizeof(Vec3) == 12 && sizeof(Color) == 12, "Vec3/Color must be 3 packed floats");
// A new PointCloud array or octree option must be added to the file (and kCloudFormatVersion
// bumped), or a cloud read back from disk would silently lack it.
static_assert(sizeof(PointCloud) == 12 * sizeof(std::vector<float>) &&
                  PointCloud::kBytesPerSurfel == 4 * 12 + 4 + 3 * 12 + 4,
              "PointCloud changed: update cloud_file.cpp and bump kCloudFormatVersion");
static_assert(sizeof(OctreeOptions) == 16 && sizeof(VmfLobe) == 28,
              "OctreeOptions changed: update cloud_file.cpp and bump kCloudFormatVersion");

class Writer {
  public:
    std::vector<uint8_t> out;
    void raw(const void* p, size_t n) {
        const auto* b = static_cast<const uint8_t*>(p);
        out.insert(out.end(), b, b + n);
    }
    template <typename T>
    void pod(T v) {
        raw(&v, sizeof v);
    }
    void str(const std::string& s) {
        pod(uint32_t(s.size()));
        raw(s.data(), s.size());
    }
    template <typename T>
    void array(const std::vector<T>& v) {
        raw(v.data(), v.size() * sizeof(T));
    }
};

class Reader {
  public:
    Reader(const uint8_t* p, size_t n) : p_(p), end_(p + n) {}
    void raw(void* dst, size_t n) {
        if (size_t(end_ - p_) < n) throw CorruptCloudFile("truncated payload");
        if (n == 0) return;  // an empty cloud's vectors have data() == nullptr: memcpy UB
        std::memcpy(dst, p_, n);
        p_ += n;
    }
    template <typename T>
    T pod() {
        T v;
        raw(&v, sizeof v);
        return v;
    }
    std::string str() {
        uint32_t n = pod<uint32_t>();
        if (n > left()) throw CorruptCloudFile("string past the end");
        std::string s(reinterpret_cast<const char*>(p_), n);
        p_ += n;
        return s;
    }
    template <typename T>
    void array(std::vector<T>& v, size_t n) {
        v.resize(n);
        raw(v.data(), n * sizeof(T));
    }
    size_t left() const { return size_t(end_ - p_); }

  private:
    const uint8_t* p_;
    const uint8_t* end_;
};

bool finite3(const Vec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// A glossy table's lobes: offsets rising from 0 to the lobe count, every lobe finite. `where`
// names the table in the error (the cloud's, or the one a bounce back).
void check_lobe_table(const std::vector<uint32_t>& offset, const std::vector<VmfLobe>& lobes,
                      const std::string& where) {
    for (size_t g = 0; g + 1 < offset.size(); ++g)
        if (offset[g + 1] < offset[g] || offset[g + 1] > lobes.size())
            throw CorruptCloudFile("bad lobe offsets" + where + " at entry " + std::to_string(g));
    if (!offset.empty() && (offset.front() != 0 || offset.back() != lobes.size()))
        throw CorruptCloudFile("lobe offsets" + where + " do not cover the lobes");
    for (const VmfLobe& l : lobes)
        if (!finite3(l.amplitude) || !finite3(l.mean) || !std::isfinite(l.sharpness) ||
            l.sharpness < 0.0f)
            throw CorruptCloudFile("non-finite lobe" + where);
}

}  // namespace

std::vector<uint8_t> encode_cloud(const BakedCloud& baked, const CloudFileMeta& meta) {
    const PointCloud& c = baked.cloud;
    const size_t n = c.size();
    if (c.normals.size() != n || c.areas.size() != n || c.albedo.size() != n ||
        c.emission.size() != n || c.reflected.size() != n || c.triangle.size() != n ||
        c.edge1.size() != n || c.edge2.size() != n)
        throw std::runtime_error("point cloud arrays differ in length");
    Writer w;
    w.out.reserve(kHeaderBytes + c.size() * PointCloud::kBytesPerSurfel + 4096);
    w.raw(kMagic, 8);
    w.pod(kCloudFormatVersion);
    w.pod(uint32_t(0));
    w.pod(uint64_t(0));  // payload size, patched below
    w.pod(uint64_t(0));  // checksum, patched below
    w.str(meta.key);
    w.pod(uint8_t(meta.include_emission));
    w.pod(int32_t(meta.octree.leaf_size));
    w.pod(uint8_t(meta.octree.cluster_sh));
    w.pod(float(meta.octree.sh_tolerance));
    w.pod(uint64_t(c.size()));
    w.array(c.positions);
    w.array(c.normals);
    w.array(c.areas);
    w.array(c.albedo);
    w.array(c.emission);
    w.array(c.reflected);
    w.array(c.triangle);
    w.array(c.edge1);
    w.array(c.edge2);
    // The glossy table (NDPBGI), empty for diffuse scenes.
    if (c.lobe_offset.size() != (c.glossy.empty() ? 0 : c.glossy.size() + 1))
        throw std::runtime_error("glossy table and lobe offsets differ in length");
    w.pod(int32_t(meta.octree.max_lobes));
    w.pod(uint64_t(c.glossy.size()));
    w.pod(uint64_t(c.lobes.size()));
    w.array(c.glossy);
    w.array(c.lobe_offset);
    w.array(c.lobes);
    // The cloud one bounce back (BakedCloud::one_back): its radiance and lobes; the geometry and
    // the glossy table are the cloud's.
    const CloudLevel* back = baked.one_back.get();
    w.pod(uint8_t(back ? 1 : 0));
    if (back) {
        if (back->cloud.reflected.size() != n ||
            back->cloud.lobe_offset.size() != c.lobe_offset.size())
            throw std::runtime_error("the cloud one bounce back differs in length");
        w.array(back->cloud.reflected);
        w.pod(uint64_t(back->cloud.lobes.size()));
        w.array(back->cloud.lobe_offset);
        w.array(back->cloud.lobes);
    }
    w.pod(uint32_t(baked.stats.timings_ms.size()));
    for (const auto& [k, v] : baked.stats.timings_ms) {
        w.str(k);
        w.pod(double(v));
    }
    w.pod(uint32_t(baked.stats.counts.size()));
    for (const auto& [k, v] : baked.stats.counts) {
        w.str(k);
        w.pod(double(v));
    }
    const uint64_t payload = w.out.size() - kHeaderBytes;
    const uint64_t sum = fnv1a64(w.out.data() + kHeaderBytes, payload);
    std::memcpy(w.out.data() + 16, &payload, 8);
    std::memcpy(w.out.data() + 24, &sum, 8);
    return std::move(w.out);
}

std::shared_ptr<const BakedCloud> decode_cloud(const uint8_t* data, size_t size,
                                               const std::string& expected_key) {
    if (size < kHeaderBytes) throw CorruptCloudFile("shorter than the header");
    if (std::memcmp(data, kMagic, 8) != 0) throw CorruptCloudFile("bad magic");
    uint32_t version;
    std::memcpy(&version, data + 8, 4);
    if (version != kCloudFormatVersion)
        throw CorruptCloudFile("format version " + std::to_string(version) + ", expected " +
                               std::to_string(kCloudFormatVersion));
    uint64_t payload, sum;
    std::memcpy(&payload, data + 16, 8);
    std::memcpy(&sum, data + 24, 8);
    if (payload != size - kHeaderBytes)
        throw CorruptCloudFile("payload is " + std::to_string(size - kHeaderBytes) +
                               " bytes, header says " + std::to_string(payload));
    if (fnv1a64(data + kHeaderBytes, payload) != sum) throw CorruptCloudFile("checksum mismatch");

    Reader r(data + kHeaderBytes, payload);
    if (r.str() != expected_key) throw CorruptCloudFile("file belongs to another cache key");
    const bool include_emission = r.pod<uint8_t>() != 0;
    OctreeOptions options;
    options.leaf_size = r.pod<int32_t>();
    options.cluster_sh = r.pod<uint8_t>() != 0;
    options.sh_tolerance = r.pod<float>();
    if (options.leaf_size < 1 || options.leaf_size > 256 || !std::isfinite(options.sh_tolerance))
        throw CorruptCloudFile("bad octree options");
    const uint64_t n = r.pod<uint64_t>();
    // Check the count against what is actually there before allocating anything.
    if (n > r.left() / PointCloud::kBytesPerSurfel || n > 0xffffffffull)
        throw CorruptCloudFile("surfel count " + std::to_string(n) + " past the end of the file");

    auto baked = std::make_shared<BakedCloud>();
    PointCloud& c = baked->cloud;
    r.array(c.positions, size_t(n));
    r.array(c.normals, size_t(n));
    r.array(c.areas, size_t(n));
    r.array(c.albedo, size_t(n));
    r.array(c.emission, size_t(n));
    r.array(c.reflected, size_t(n));
    r.array(c.triangle, size_t(n));
    r.array(c.edge1, size_t(n));
    r.array(c.edge2, size_t(n));
    for (size_t i = 0; i < n; ++i)
        if (!finite3(c.positions[i]) || !finite3(c.normals[i]) || !std::isfinite(c.areas[i]) ||
            !finite3(c.reflected[i]) || !finite3(c.emission[i]) || !finite3(c.edge1[i]) ||
            !finite3(c.edge2[i]))
            throw CorruptCloudFile("non-finite value at surfel " + std::to_string(i));
    options.max_lobes = r.pod<int32_t>();
    if (options.max_lobes < 1 || options.max_lobes > 8) throw CorruptCloudFile("bad max_lobes");
    const uint64_t ng = r.pod<uint64_t>(), nl = r.pod<uint64_t>();
    if (ng > n || nl > r.left() / sizeof(VmfLobe) || (ng == 0 && nl != 0))
        throw CorruptCloudFile("glossy table sizes past the end of the file");
    r.array(c.glossy, size_t(ng));
    r.array(c.lobe_offset, ng == 0 ? 0 : size_t(ng + 1));
    r.array(c.lobes, size_t(nl));
    for (size_t g = 0; g < ng; ++g)
        if (c.glossy[g] >= n || (g > 0 && c.glossy[g] <= c.glossy[g - 1]))
            throw CorruptCloudFile("bad glossy table at entry " + std::to_string(g));
    check_lobe_table(c.lobe_offset, c.lobes, "");
    std::shared_ptr<CloudLevel> back;
    if (r.pod<uint8_t>() != 0) {
        back = std::make_shared<CloudLevel>();
        PointCloud& b = back->cloud;
        b = c;
        r.array(b.reflected, size_t(n));
        for (const Vec3& v : b.reflected)
            if (!finite3(v)) throw CorruptCloudFile("non-finite radiance one bounce back");
        const uint64_t bl = r.pod<uint64_t>();
        if (bl > r.left() / sizeof(VmfLobe) || (ng == 0 && bl != 0))
            throw CorruptCloudFile("lobes one bounce back past the end of the file");
        r.array(b.lobe_offset, ng == 0 ? 0 : size_t(ng + 1));
        r.array(b.lobes, size_t(bl));
        check_lobe_table(b.lobe_offset, b.lobes, " one bounce back");
    }
    for (int section = 0; section < 2; ++section) {
        auto& map = section == 0 ? baked->stats.timings_ms : baked->stats.counts;
        uint32_t count = r.pod<uint32_t>();
        if (count > 4096) throw CorruptCloudFile("too many stats entries");
        for (uint32_t i = 0; i < count; ++i) {
            std::string k = r.str();
            map[k] = r.pod<double>();
        }
    }
    if (r.left() != 0) throw CorruptCloudFile("trailing bytes");
    baked->octree = Octree::build(c, options, include_emission);
    if (back) {
        back->octree = Octree::build(back->cloud, options, include_emission);
        baked->one_back = std::move(back);
    }
    return baked;
}

}  // namespace pbgi::server
