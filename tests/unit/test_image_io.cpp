// EXR and PNG files, written and read: pbgi's own EXRs keep the channel layout, types and values
// exactly; EXRs written by other tools (Cycles' RGBA ZIP float, every lossless compression, half,
// tiled, a data window away from the origin) read back to their R, G, B; broken or non-RGB files
// are an OutputError naming the file; PNGs decode (stb_image, an independent reader) to the
// sRGB bytes of the image. Metric: exact equality of floats and bytes (all of it lossless).
#include <Imath/half.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfTiledOutputFile.h>
#include <stb/stb_image.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "image/image.h"
#include "scene/texture.h"
#include "util/error.h"
#include "util/parallel.h"

using namespace pbgi;

namespace {

// Value of channel c (0 R, 1 G, 2 B, 3 A) at (x, y): distinct, exact in half and in float.
float pattern(int x, int y, int c) {
    return float(x) * 0.25f + float(y) * 4.0f + float(c) * 0.125f;
}

// Writes an R, G, B, A file the way another renderer would, straight through OpenEXR; `origin`
// is the data window's corner, `tile` > 0 makes it tiled.
void write_foreign(const std::string& path, int w, int h, Imf::Compression compression,
                   Imf::PixelType type, Imath::V2i origin = {0, 0}, int tile = 0) {
    const Imath::Box2i window(origin, origin + Imath::V2i(w - 1, h - 1));
    Imf::Header header(window, window);
    header.compression() = compression;
    const char* names[4] = {"R", "G", "B", "A"};
    std::vector<float> f(size_t(w) * size_t(h) * 4);
    std::vector<Imath::half> hv(f.size());
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 4; ++c) {
                const size_t i = (size_t(y) * size_t(w) + size_t(x)) * 4 + size_t(c);
                f[i] = pattern(x, y, c);
                hv[i] = Imath::half(f[i]);
            }
    const size_t size = type == Imf::HALF ? sizeof(Imath::half) : sizeof(float);
    const char* base = type == Imf::HALF ? reinterpret_cast<const char*>(hv.data())
                                         : reinterpret_cast<const char*>(f.data());
    Imf::FrameBuffer frame;
    for (int c = 0; c < 4; ++c) {
        header.channels().insert(names[c], Imf::Channel(type));
        frame.insert(names[c], Imf::Slice::Make(type, base + size_t(c) * size, window, 4 * size,
                                                4 * size * size_t(w)));
    }
    if (tile > 0) {
        header.setTileDescription(Imf::TileDescription(unsigned(tile), unsigned(tile)));
        Imf::TiledOutputFile out(path.c_str(), header);
        out.setFrameBuffer(frame);
        out.writeTiles(0, out.numXTiles() - 1, 0, out.numYTiles() - 1);
    } else {
        Imf::OutputFile out(path.c_str(), header);
        out.setFrameBuffer(frame);
        out.writePixels(h);
    }
}

void require_pattern(const Image& img, int w, int h) {
    REQUIRE(img.width == w);
    REQUIRE(img.height == h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            CAPTURE(x, y);
            REQUIRE(img.at(x, y) == Color(pattern(x, y, 0), pattern(x, y, 1), pattern(x, y, 2)));
        }
}

std::string read_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
}

Image gradient(int w, int h) {
    Image img(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            img.at(x, y) = Color(float(x) / float(w), float(y) / float(h), 0.3f * float(x + y));
    Aov& depth = img.add_aov("depth", {"Z"});
    for (size_t i = 0; i < depth.data.size(); ++i) depth.data[i] = 1.0f + float(i);
    Aov& normal = img.add_aov("normal", {"X", "Y", "Z"});
    for (size_t i = 0; i < normal.data.size(); ++i) normal.data[i] = -0.5f * float(i % 7);
    return img;
}

}  // namespace

TEST_CASE("image io: EXRs of other tools read back exactly", "[image]") {
    const std::string path = "test_image_io_foreign.exr";
    struct Case {
        const char* what;
        Imf::Compression compression;
        Imf::PixelType type;
        Imath::V2i origin;
        int tile;
    } cases[] = {
        {"Cycles: RGBA, ZIP, float", Imf::ZIP_COMPRESSION, Imf::FLOAT, {0, 0}, 0},
        {"no compression", Imf::NO_COMPRESSION, Imf::FLOAT, {0, 0}, 0},
        {"RLE", Imf::RLE_COMPRESSION, Imf::FLOAT, {0, 0}, 0},
        {"ZIPS", Imf::ZIPS_COMPRESSION, Imf::FLOAT, {0, 0}, 0},
        {"PIZ, half", Imf::PIZ_COMPRESSION, Imf::HALF, {0, 0}, 0},
        {"data window at (-3, 5)", Imf::PIZ_COMPRESSION, Imf::FLOAT, {-3, 5}, 0},
        {"tiled 16x16, ZIP, half", Imf::ZIP_COMPRESSION, Imf::HALF, {2, -7}, 16},
    };
    for (const Case& c : cases) {
        SECTION(c.what) {
            write_foreign(path, 37, 21, c.compression, c.type, c.origin, c.tile);
            require_pattern(read_exr(path), 37, 21);
        }
    }
    std::remove(path.c_str());
}

TEST_CASE("image io: pbgi's EXR keeps channels, types and values", "[image]") {
    const Image img = gradient(19, 7);
    const std::string path = "test_image_io_own.exr";
    for (bool half : {false, true}) {
        CAPTURE(half);
        EncodeOptions opt;
        opt.half = half;
        write_image(img, path, opt);
        Imf::InputFile in(path.c_str());
        const Imf::Header& header = in.header();
        REQUIRE(header.compression() == Imf::ZIP_COMPRESSION);
        const Imath::Box2i window = header.dataWindow();
        REQUIRE(window.min == Imath::V2i(0, 0));
        REQUIRE(window.max == Imath::V2i(18, 6));
        std::vector<std::string> names;
        for (auto it = header.channels().begin(); it != header.channels().end(); ++it) {
            names.push_back(it.name());
            REQUIRE(it.channel().type == (half ? Imf::HALF : Imf::FLOAT));
        }
        // EXR stores channels sorted by name.
        REQUIRE(names == std::vector<std::string>{"B", "G", "R", "depth.Z", "normal.X", "normal.Y",
                                                  "normal.Z"});
        // Every AOV value, as float (halves converted back: these are all exact in half).
        std::vector<float> z(img.pixels.size()), nx(img.pixels.size());
        Imf::FrameBuffer frame;
        frame.insert("depth.Z", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(z.data()),
                                           sizeof(float), sizeof(float) * 19));
        frame.insert("normal.X", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(nx.data()),
                                            sizeof(float), sizeof(float) * 19));
        in.setFrameBuffer(frame);
        in.readPixels(0, 6);
        for (size_t i = 0; i < z.size(); ++i) {
            REQUIRE(z[i] == img.aovs[0].data[i]);
            REQUIRE(nx[i] == img.aovs[1].data[i * 3]);
        }
        const Image back = read_exr(path);
        REQUIRE(back.width == 19);
        REQUIRE(back.height == 7);
        for (size_t i = 0; i < img.pixels.size(); ++i)
            REQUIRE(back.pixels[i] == (half ? Color(float(Imath::half(img.pixels[i].x)),
                                                    float(Imath::half(img.pixels[i].y)),
                                                    float(Imath::half(img.pixels[i].z)))
                                            : img.pixels[i]));
    }
    // No AOVs: R, G, B only; the bytes in memory are the bytes on disk.
    EncodeOptions opt;
    opt.write_aovs = false;
    write_image(img, path, opt);
    const std::vector<unsigned char> bytes = encode_image(img, opt);
    REQUIRE(read_file(path) == std::string(bytes.begin(), bytes.end()));
    Imf::InputFile in(path.c_str());
    int channels = 0;
    for (auto it = in.header().channels().begin(); it != in.header().channels().end(); ++it)
        ++channels;
    REQUIRE(channels == 3);
    std::remove(path.c_str());
}

TEST_CASE("image io: NaN, Inf and out-of-range halves are cleaned and counted", "[image]") {
    Image img(4, 1);
    img.pixels = {Color(NAN, 1.0f, 2.0f), Color(INFINITY, -INFINITY, 1e6f),
                  Color(-1e6f, 65504.0f, 0.5f), Color(1.0f)};
    Aov& depth = img.add_aov("depth", {"Z"});
    depth.data = {NAN, 1e5f, 3.0f, 4.0f};
    const std::string path = "test_image_io_clean.exr";
    EncodeOptions opt;
    opt.half = true;
    EncodeReport report;
    write_image(img, path, opt, &report);
    CHECK(report.nonfinite_replaced == 4);  // NaN, Inf, -Inf in the beauty, NaN in depth
    CHECK(report.saturated == 3);           // 1e6, -1e6, depth 1e5
    const Image back = read_exr(path);
    REQUIRE(back.pixels[0] == Color(0.0f, 1.0f, 2.0f));
    REQUIRE(back.pixels[1] == Color(0.0f, 0.0f, 65504.0f));
    REQUIRE(back.pixels[2] == Color(-65504.0f, 65504.0f, 0.5f));
    // PNG has no AOVs and no halves: only the beauty's 3 non-finite values are counted.
    opt = EncodeOptions();
    opt.format = ImageFormat::Png;
    encode_image(img, opt, &report);
    CHECK(report.nonfinite_replaced == 3);
    CHECK(report.saturated == 0);
    std::remove(path.c_str());
}

TEST_CASE("image io: broken, missing and non-RGB EXRs are an OutputError", "[image]") {
    const std::string path = "test_image_io_bad.exr";
    auto message = [&]() -> std::string {
        try {
            read_exr(path);
        } catch (const OutputError& e) {
            return e.what();
        }
        return "no error";
    };
    std::remove(path.c_str());
    CHECK_THAT(message(), Catch::Contains(path) && Catch::Contains("cannot read"));

    {
        // Luminance only: not RGB.
        Imf::Header header(4, 4);
        header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
        std::vector<float> y(16, 1.0f);
        Imf::FrameBuffer frame;
        frame.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(y.data()), sizeof(float),
                                     4 * sizeof(float)));
        Imf::OutputFile out(path.c_str(), header);
        out.setFrameBuffer(frame);
        out.writePixels(4);
    }
    CHECK_THAT(message(), Catch::Contains(path) && Catch::Contains("not an RGB image"));

    std::ofstream(path, std::ios::binary) << "not an EXR at all";
    CHECK_THAT(message(), Catch::Contains(path) && Catch::Contains("cannot read"));

    // A real file cut in the middle of its pixel data.
    write_image(gradient(64, 64), path, EncodeOptions());
    const std::string whole = read_file(path);
    std::ofstream(path, std::ios::binary | std::ios::trunc) << whole.substr(0, whole.size() / 2);
    CHECK_THAT(message(), Catch::Contains(path));
    std::remove(path.c_str());
}

TEST_CASE("image io: PNG decodes to the image's sRGB bytes", "[image]") {
    const Image img = gradient(23, 9);
    EncodeOptions opt;
    opt.format = ImageFormat::Png;
    const std::vector<unsigned char> png = encode_image(img, opt);
    int w = 0, h = 0, channels = 0;
    unsigned char* rgb = stbi_load_from_memory(png.data(), int(png.size()), &w, &h, &channels, 0);
    REQUIRE(rgb != nullptr);
    REQUIRE(w == 23);
    REQUIRE(h == 9);
    REQUIRE(channels == 3);
    for (size_t i = 0; i < img.pixels.size(); ++i)
        for (int c = 0; c < 3; ++c) {
            const float v = std::isfinite(img.pixels[i][c]) ? img.pixels[i][c] : 0.0f;
            REQUIRE(int(rgb[i * 3 + size_t(c)]) == int(std::lround(linear_to_srgb(v) * 255.0f)));
        }
    stbi_image_free(rgb);
}

TEST_CASE("image io: sizes and file names are checked", "[image]") {
    Image empty;
    REQUIRE_THROWS_AS(encode_image(empty, EncodeOptions()), OutputError);
    REQUIRE(format_from_path("a.EXR") == ImageFormat::Exr);
    REQUIRE(format_from_path("b.png") == ImageFormat::Png);
    REQUIRE_THROWS_AS(format_from_path("c.tiff"), OutputError);
    // A folder that does not exist: an OutputError, not a crash or a silent success.
    const std::string path = "no_such_folder_for_image_io/x.exr";
    REQUIRE_THROWS_AS(write_image(gradient(2, 2), path, EncodeOptions()), OutputError);
}

TEST_CASE("image io: EXR bytes are the same for any thread count", "[image]") {
    // 200 lines: 13 ZIP blocks of 16, compressed on OpenEXR's pool when threads > 1.
    const Image img = gradient(64, 200);
    std::vector<unsigned char> one, four;
    {
        ThreadLimit limit(1);
        one = encode_image(img, EncodeOptions());
    }
    {
        ThreadLimit limit(4);
        four = encode_image(img, EncodeOptions());
    }
    REQUIRE(one.size() > 0);
    REQUIRE(one == four);
}
