// What a compositor reads from pbgi's EXR: an alpha channel (the fraction of samples that hit),
// an emission AOV so that direct + indirect + emission = beauty on every pixel (emitters
// included), depth +inf where nothing was hit (in float and half), and the header metadata
// pbrt-v4 writes: worldToNDC takes a hit's world position to its pixel, worldToCamera to camera
// space (x right, y up, z forward). Metric: 1e-5 relative for the sums (float rounding of
// double means), 1e-4 of a pixel for the projection.
#include <Imath/ImathMatrix.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfStringAttribute.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "image/image.h"
#include "render/camera.h"
#include "render/render_metadata.h"
#include "support/scenes.h"

using namespace pbgi;
using namespace pbgi::test;

namespace {

constexpr float kEmitterHeight = 0.3f, kCameraHeight = 3.0f, kLe = 5.0f;

// A diffuse plane (side 2, albedo 0.5) at z = 0 under a double-sided black emitter (side 0.5,
// radiance kLe) at z = 0.3, seen from above: the emitter in the middle, the plane around it,
// background at the image's edges.
Scene emitter_over_plane() {
    Scene s = plane_scene(0.5f, 2.0f);
    Material m;
    m.base_color = Color(0.0f);
    m.emissive = Color(kLe);
    m.metallic = 0.0f;
    m.double_sided = true;
    const uint32_t mat = s.add_material(m);
    const float h = 0.25f, z = kEmitterHeight;
    s.add_quad({-h, -h, z}, {h, -h, z}, {h, h, z}, {-h, h, z}, mat);
    s.finalize();
    return s;
}

Camera above() {
    Camera c;
    c.position = Vec3(0.0f, 0.0f, kCameraHeight);
    c.forward = Vec3(0.0f, 0.0f, -1.0f);
    c.up = Vec3(0.0f, 1.0f, 0.0f);
    c.yfov = 60.0f * kPi / 180.0f;
    return c;
}

// Every channel of an EXR file, by name, as floats.
std::map<std::string, std::vector<float>> read_channels(const std::string& path, int& w, int& h,
                                                        Imf::Header* header = nullptr) {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    w = dw.max.x - dw.min.x + 1;
    h = dw.max.y - dw.min.y + 1;
    std::map<std::string, std::vector<float>> out;
    Imf::FrameBuffer frame;
    for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it) {
        std::vector<float>& v = out[it.name()];
        v.assign(size_t(w) * size_t(h), -1.0f);
        frame.insert(it.name(), Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(v.data()),
                                           sizeof(float), sizeof(float) * size_t(w)));
    }
    file.setFrameBuffer(frame);
    file.readPixels(dw.min.y, dw.max.y);
    if (header) *header = file.header();
    return out;
}

RenderSettings small(RenderMethod method, int spp) {
    RenderSettings s;
    s.method = method;
    s.spp = spp;
    s.bounces = 1;
    s.surfel_count = 4000;
    return s;
}

}  // namespace

TEST_CASE("exr output: direct + indirect + emission = beauty, alpha, depth +inf on background",
          "[exr_output]") {
    const Scene scene = emitter_over_plane();
    for (RenderMethod method : {RenderMethod::Pbgi, RenderMethod::PathTrace}) {
        for (bool half : {false, true}) {
            CAPTURE(int(method), half);
            const int w = 32, h = 32;
            RenderResult r = render_scene(scene, above(), w, h, small(method, 4));
            const std::string path = "test_exr_output.exr";
            EncodeOptions enc;
            enc.half = half;
            EncodeReport report;
            write_image(r.image, path, enc, &report);
            REQUIRE(report.nonfinite_replaced == 0);
            int fw = 0, fh = 0;
            auto ch = read_channels(path, fw, fh);
            std::remove(path.c_str());
            REQUIRE(fw == w);
            for (const char* name : {"A", "emission.R", "direct.G", "indirect.B", "depth.Z"})
                REQUIRE(ch.count(name) == 1);
            const float tol = half ? 2e-3f : 1e-5f;  // half: each layer rounded on its own
            int emitter_pixels = 0, background = 0, partial = 0;
            for (size_t i = 0; i < size_t(w * h); ++i) {
                for (const char* c : {"R", "G", "B"}) {
                    const float beauty = ch[c][i];
                    const float sum = ch[std::string("direct.") + c][i] +
                                      ch[std::string("indirect.") + c][i] +
                                      ch[std::string("emission.") + c][i];
                    REQUIRE(std::abs(sum - beauty) <= tol * std::max(1.0f, beauty));
                }
                const float a = ch["A"][i], z = ch["depth.Z"][i];
                REQUIRE(a >= 0.0f);
                REQUIRE(a <= 1.0f);
                if (a == 0.0f) {
                    ++background;
                    REQUIRE(z == INFINITY);
                    REQUIRE(ch["R"][i] == 0.0f);
                } else {
                    REQUIRE(std::isfinite(z));
                    if (a < 1.0f) ++partial;
                }
                // Wholly on the black emitter: emission is all of the beauty, at its radiance.
                if (a == 1.0f && std::abs(z - (kCameraHeight - kEmitterHeight)) < 0.01f &&
                    ch["emission.R"][i] == Approx(kLe).epsilon(1e-3)) {
                    ++emitter_pixels;
                    REQUIRE(ch["R"][i] == Approx(kLe).epsilon(1e-3));
                }
            }
            CAPTURE(emitter_pixels, background, partial);
            // The emitter spans 32 x 0.25 / 1.73 = 4.6 pixels each way; the plane, 18.5 of the
            // 32, leaves at least 32^2 - 20^2 = 624 pixels wholly background.
            REQUIRE(emitter_pixels >= 9);
            REQUIRE(background >= 624);
            REQUIRE(partial > 0);  // 4 samples a pixel on the plane's edges
            REQUIRE(ch["A"][size_t(16 * w + 16)] == 1.0f);
        }
    }
}

TEST_CASE("exr output: worldToNDC and worldToCamera take hits to their pixels", "[exr_output]") {
    const Scene scene = emitter_over_plane();
    const int w = 40, h = 30;  // not square: the aspect ratio enters worldToNDC
    RenderSettings s = small(RenderMethod::Pbgi, 1);  // one sample, at the pixel's centre
    for (bool ortho : {false, true}) {
        CAPTURE(ortho);
        Camera cam = above();
        cam.orthographic = ortho;
        cam.ymag = 1.2f;
        RenderResult r = render_scene(scene, cam, w, h, s);
        RenderJob job;
        job.width = w;
        job.height = h;
        job.camera = cam;
        job.settings = s;
        r.image.metadata = render_metadata(job, 1.5);
        r.image.metadata.strings = {{"software", "pbgi test"}, {"pbgi.settings", "{}"}};
        const std::string path = "test_exr_output_meta.exr";
        write_image(r.image, path, EncodeOptions{});
        int fw = 0, fh = 0;
        Imf::Header header;
        auto ch = read_channels(path, fw, fh, &header);
        std::remove(path.c_str());
        const Imath::M44f ndc = header.typedAttribute<Imf::M44fAttribute>("worldToNDC").value();
        const Imath::M44f cam_m =
            header.typedAttribute<Imf::M44fAttribute>("worldToCamera").value();
        REQUIRE(header.typedAttribute<Imf::IntAttribute>("samplesPerPixel").value() == 1);
        REQUIRE(header.typedAttribute<Imf::StringAttribute>("software").value() == "pbgi test");
        REQUIRE(header.findTypedAttribute<Imf::StringAttribute>("pbgi.settings") != nullptr);
        // World +x is image right, +y image up, the camera looks down -z from height 3.
        Imath::V3f c;
        cam_m.multVecMatrix(Imath::V3f(1.0f, 2.0f, 0.5f), c);
        REQUIRE(c.x == Approx(1.0f));
        REQUIRE(c.y == Approx(2.0f));
        REQUIRE(c.z == Approx(kCameraHeight - 0.5f));
        const CameraRays rays(cam, w, h);
        int checked = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const float depth = ch["depth.Z"][size_t(y * w + x)];
                if (!std::isfinite(depth)) continue;
                const Ray ray = rays.generate(float(x) + 0.5f, float(y) + 0.5f);
                const Vec3 p = ray.origin + depth * ray.direction;
                Imath::V3f q;
                ndc.multVecMatrix(Imath::V3f(p.x, p.y, p.z), q);  // divides by w
                REQUIRE(q.x * float(w) == Approx(float(x) + 0.5f).margin(1e-3));
                REQUIRE(q.y * float(h) == Approx(float(y) + 0.5f).margin(1e-3));
                ++checked;
            }
        REQUIRE(checked > w * h / 4);
    }
}
