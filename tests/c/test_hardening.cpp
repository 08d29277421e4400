// Input the library used to accept and then crash, hang or exhaust memory on,
// wrong error codes for corrupt meshes, ODE writing to stderr, the parameter table and
// the annotation cost of a long focal length.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "config.hpp"
#include "drop_meshes.hpp"
#include "expect_error.hpp"
#include "context.hpp"
#include "core/error.hpp"
#include "scene/mesh_io.hpp"
#include "scene/scene.hpp"
#include "stereo/sgbm_opencv.hpp"

using namespace sgg::detail;
using sgg::test::expect_error;

namespace {

std::filesystem::path scratch_dir(const std::string& name) {
    auto dir = std::filesystem::temp_directory_path() / ("sgmgrasp_hardening_" + name);
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir;
}

void write_file(const std::filesystem::path& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary) << bytes;
}

// A box as OBJ text, its coordinates printed exactly.
std::string box_obj(double hx, double hy, double hz) {
    std::string s;
    char line[128];
    for (int i = 0; i < 8; ++i) {
        std::snprintf(line, sizeof(line), "v %.9g %.9g %.9g\n", (i & 1 ? hx : -hx), (i & 2 ? hy : -hy),
                      (i & 4 ? hz : -hz));
        s += line;
    }
    // Outward-facing quads as triangles (1-based): -z, +z, -y, +y, -x, +x.
    s += "f 1 3 4\nf 1 4 2\nf 5 6 8\nf 5 8 7\nf 1 2 6\nf 1 6 5\nf 3 7 8\nf 3 8 4\nf 1 5 7\nf 1 7 3\nf 2 4 8\nf 2 8 6\n";
    return s;
}

sgg_config small_config() {
    sgg_config c = default_config();
    c.width = 128;
    c.height = 96;
    c.focal_px = 108.6;
    c.cx = 63.5;
    c.cy = 47.5;
    c.sgm.num_disparities = 32;
    return c;
}

Status load_status(const std::filesystem::path& file, std::string* message = nullptr) {
    try {
        load_mesh_file(file.string(), 1.0, 0.0);
    } catch (const Error& e) {
        if (message) *message = e.what();
        return e.status();
    }
    return kOk;
}

}  // namespace

TEST(Hardening, CorruptMeshContentIsEMeshNamingTheFile) {
    const auto dir = scratch_dir("corrupt");
    std::mt19937 rng(12);
    std::string random_bytes(4096, '\0');
    for (auto& c : random_bytes) c = char(rng());
    std::string lying_stl(84, '\0');  // binary STL header claiming 10^6 facets, with none
    const uint32_t facets = 1000000;
    std::memcpy(&lying_stl[80], &facets, 4);
    const std::pair<const char*, std::string> cases[] = {
        {"empty.obj", ""},
        {"empty.stl", ""},
        {"nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"},
        {"inf.obj", "v inf 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"},
        {"badindex.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 77777\n"},
        {"badindex.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                         "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                         "0 0 0\n1 0 0\n0 1 0\n3 0 1 77777\n"},
        {"random.stl", random_bytes},
        {"random.ply", random_bytes},
        {"random.obj", random_bytes},
        {"lying.stl", lying_stl},
        {"lying.off", "OFF\n1000000000 1000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"},
        {"lying.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 2147483648\nproperty float x\n"
                      "property float y\nproperty float z\nend_header\n0000"},
        {"lying_ascii.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                            "property float z\nelement face 4000000000\nproperty list uchar int vertex_indices\n"
                            "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"},
        // Found by the fuzz target: assimp aborted (ai_assert in TriangulateProcess) on these.
        {"truncated.ply", "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
                          "property float z\nelement face 12\nproperty list uchar int vertex_indices\n"
                          "end_header\n-0.02 -0.02 -0.02\n0.02 -0.02 -0.02\n-0.02 0.02 -0.02\n"},
        {"truncated_binary.ply", std::string("ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
                                             "property float x\nproperty float y\nproperty float z\n"
                                             "element face 1\nproperty list uchar int vertex_indices\n"
                                             "end_header\n") + std::string(36, '\0') + "\x03" + std::string(8, '\0')},
        {"huge.obj", box_obj(1e25, 1e25, 1e25)},
        {"km.obj", box_obj(250, 250, 250)},  // 500 m: ODE fails on it, so does the loader now
    };
    for (const auto& [name, bytes] : cases) {
        write_file(dir / name, bytes);
        std::string message;
        const auto t0 = std::chrono::steady_clock::now();
        EXPECT_EQ(load_status(dir / name, &message), kBadMesh) << name << ": " << message;
        EXPECT_NE(message.find(name), std::string::npos) << message;
        EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0) << name;
    }
}

TEST(Hardening, BadIndexPlyAloneInItsDirectoryIsRefusedBySggCtxNew) {
    // Used to segfault inside assimp's JoinIdenticalVertices.
    const auto dir = scratch_dir("ply_alone");
    write_file(dir / "bad.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 77777\n");
    sgg_config c = small_config();
    c.object_source = SGG_OBJECTS_MESH_DIR;
    const std::string d = dir.string();
    c.mesh_dir = d.c_str();
    expect_error(kBadMesh, "bad.ply", [&] { Context ctx(c); });
}

TEST(Hardening, LongSingleLineObjIsEMeshWithAReason) {
    const auto dir = scratch_dir("long_line");
    write_file(dir / "line.obj", std::string(3 * 1024 * 1024, 'v'));
    std::string message;
    EXPECT_EQ(load_status(dir / "line.obj", &message), kBadMesh) << message;
    EXPECT_GT(message.size(), std::string("mesh file '") .size() + (dir / "line.obj").string().size() + 30) << message;
}

TEST(Hardening, SymlinkLoopIsEIoNotInternal) {
    const auto dir = scratch_dir("loop");
    std::filesystem::create_symlink(dir / "b.obj", dir / "a.obj");
    std::filesystem::create_symlink(dir / "a.obj", dir / "b.obj");
    std::string message;
    EXPECT_EQ(load_status(dir / "a.obj", &message), kIo) << message;
    expect_error(kIo, ".obj", [&] { list_mesh_files(dir.string()); });
}

TEST(Hardening, LargeAndFlatMeshesLoadWithAWarning) {
    const auto dir = scratch_dir("warnings");
    write_file(dir / "big.obj", box_obj(20, 10, 5));            // 40 m: metres where mm were meant
    write_file(dir / "sheet.obj", "v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 4\n");
    write_file(dir / "fine.obj", box_obj(0.02, 0.01, 0.005));
    std::vector<std::string> warnings;
    load_mesh_file((dir / "fine.obj").string(), 1.0, 0.0, &warnings);
    EXPECT_TRUE(warnings.empty());
    load_mesh_file((dir / "big.obj").string(), 1.0, 0.0, &warnings);
    ASSERT_EQ(warnings.size(), 1u);
    EXPECT_NE(warnings[0].find("mesh_scale"), std::string::npos) << warnings[0];
    load_mesh_file((dir / "big.obj").string(), 0.001, 0.0, &warnings);  // in mm: fine
    EXPECT_EQ(warnings.size(), 1u);
    load_mesh_file((dir / "sheet.obj").string(), 1.0, 0.0, &warnings);
    ASSERT_EQ(warnings.size(), 2u);
    EXPECT_NE(warnings[1].find("flat"), std::string::npos) << warnings[1];
    // The same sheet tilted in its file, so that its bounding box is 7 cm thick: still flat.
    write_file(dir / "tilted_sheet.obj",
               "v 0 0 0\nv 0.1 0.05 0.05\nv 0.1 0.1 0\nv 0 0.05 -0.05\nf 1 2 3\nf 1 3 4\n");
    load_mesh_file((dir / "tilted_sheet.obj").string(), 1.0, 0.0, &warnings);
    ASSERT_EQ(warnings.size(), 3u);
    EXPECT_NE(warnings[2].find("flat"), std::string::npos) << warnings[2];
    // A thin but solid plate, tilted: 2 mm thick, no warning.
    Mesh plate = make_box(0.1, 0.06, 0.002);
    plate.transform(Eigen::Affine3d(Eigen::AngleAxisd(0.7, Vec3d(1, 2, 0.5).normalized())));
    sgg::drop_meshes::write_obj((dir / "plate.obj").string(), plate);
    load_mesh_file((dir / "plate.obj").string(), 1.0, 0.0, &warnings);
    EXPECT_EQ(warnings.size(), 3u);
}

TEST(Hardening, OdeNeverWritesToStderrAndItsMessagesReachTheSample) {
    // 16 detailed objects in the smallest bin: ODE's trimesh-trimesh collider reports
    // "contact hash table bucket overflow" through dMessage, which printed to stderr.
    sgg_config c = small_config();
    c.procedural_detail = 128;
    c.min_objects = c.max_objects = 16;
    c.use_bin = 1;
    c.bin_inner_x = c.bin_inner_y = 0.1;
    c.bin_inner_z = 0.02;
    c.physics_time_limit_s = 1.0;
    c.annotate = 0;
    c.matcher = SGG_MATCHER_NONE;
    Context ctx(c);
    std::fflush(stderr);
    const auto capture = std::filesystem::temp_directory_path() / "sgmgrasp_hardening_stderr.txt";
    const int saved = dup(2);
    FILE* f = std::fopen(capture.c_str(), "w");
    ASSERT_NE(f, nullptr);
    dup2(fileno(f), 2);
    std::string warnings;
    for (uint64_t seed = 1; seed < 2; ++seed) {
        Sample s;
        try {
            ctx.generate(seed, s);
            warnings += s.warnings;
        } catch (const Error& e) {
            EXPECT_EQ(e.status(), kPhysics) << e.what();
        }
    }
    std::fflush(stderr);
    dup2(saved, 2);
    close(saved);
    std::fclose(f);
    EXPECT_EQ(std::filesystem::file_size(capture), 0u) << "ODE wrote to stderr";
    EXPECT_NE(warnings.find("bucket overflow"), std::string::npos) << warnings;
    EXPECT_NE(warnings.find(" times)"), std::string::npos) << "repeats are counted: " << warnings;
    std::printf("warnings of a drop of 16 objects in a 0.1 m bin:\n%s", warnings.c_str());
}

TEST(Hardening, LongFocalLengthAnnotatesInSeconds) {
    // focal_px = 1e5 (the documented maximum) took up to 281 s a sample, nearly all in the
    // jaw-strip test walking rectangles far larger than the image in half-pixel steps. This
    // scene at focal_px = 2e4 took 16 s of annotation before the strip was clipped to the
    // image, 6 ms after, with the same 34 grasps (same bytes: the clipped samples were all
    // outside the image).
    sgg_config c = default_config();
    c.focal_px = 20000.0;
    c.max_objects = 3;
    c.camera_aim_jitter_m = 0.0;
    c.matcher = SGG_MATCHER_NONE;
    Context ctx(c);
    Sample s;
    ctx.generate(0, s);
    std::printf("focal_px = 2e4: annotation %.0f ms, %zu grasps\n", s.times.annotate, s.grasps.size());
    EXPECT_GT(s.grasps.size(), 0u);
    EXPECT_LT(s.times.annotate, 3000.0);
    c.focal_px = 100000.0;
    Context longest(c);
    for (uint64_t seed = 0; seed < 3; ++seed) {
        longest.generate(seed, s);
        EXPECT_LT(s.times.annotate, 3000.0) << seed;
    }
}

TEST(Hardening, EveryTableRowIsFoundByNameAndHoldsItsDefault) {
    // Every row can be looked up by its name and its default lies within its bounds (one step
    // past each bound: the next test).
    ASSERT_GE(config_field_count(), 90);
    for (int32_t i = 0; i < config_field_count(); ++i) {
        const ConfigField* f = config_field(i);
        ASSERT_NE(f, nullptr);
        EXPECT_EQ(find_config_field(f->name), f);
        EXPECT_LE(f->min, f->default_value) << f->name;
        EXPECT_GE(f->max, f->default_value) << f->name;
    }
    EXPECT_EQ(config_field(config_field_count()), nullptr);
    EXPECT_EQ(config_field(-1), nullptr);
    EXPECT_EQ(find_config_field("no.such.field"), nullptr);
}

// Every row of the table, one step past each bound (1 for an int32_t, one ulp for a float or
// double), written into a default config (with the matcher or colour camera its field belongs
// to switched on) at the field's own place and checked through the C API: refused with SGG_EINVAL and a message naming the field. (That each bound itself is
// accepted is tests/python/test_config_table.py, which also moves the fields a bound depends on.)
TEST(Hardening, OneStepPastEachBoundIsRefusedThroughTheCApiNamingTheField) {
    int checked = 0;
    for (int32_t i = 0; i < config_field_count(); ++i) {
        const ConfigField& f = *config_field(i);
        for (int side = 0; side < 2; ++side) {
            sgg_config c = default_config();
            if (std::strncmp(f.name, "sgbm.", 5) == 0) c.matcher = SGG_MATCHER_OPENCV_SGBM;
            // The colour camera's fields are read with it on, its own intrinsics where it has
            // an image of its own (640 x 480: the defaults' principal point lies inside it).
            if (std::strncmp(f.name, "colour.", 7) == 0) {
                c.colour.enabled = 1;
                c.colour.width = 640;
                c.colour.height = 480;
            }
            char* at = reinterpret_cast<char*>(&c) + f.offset;
            const double bound = side == 0 ? f.min : f.max;
            if (f.integer) {
                ASSERT_EQ(f.size, sizeof(int32_t)) << f.name;
                const int32_t v = int32_t(bound) + (side == 0 ? -1 : 1);
                std::memcpy(at, &v, sizeof v);
            } else if (f.size == sizeof(float)) {
                const float v = std::nextafter(float(bound), side == 0 ? -INFINITY : INFINITY);
                std::memcpy(at, &v, sizeof v);
            } else {
                ASSERT_EQ(f.size, sizeof(double)) << f.name;
                const double v = std::nextafter(bound, side == 0 ? -INFINITY : INFINITY);
                std::memcpy(at, &v, sizeof v);
            }
            EXPECT_EQ(sgg_config_validate(&c), SGG_EINVAL) << f.name << (side == 0 ? " below " : " above ") << bound;
            EXPECT_NE(std::strstr(sgg_last_error(), f.name), nullptr) << f.name << ": " << sgg_last_error();
            ++checked;
        }
    }
    EXPECT_EQ(checked, 2 * config_field_count());
}

TEST(Hardening, FlagsDocumentedAsZeroOrOneAreChecked) {
    struct Case { const char* field; void (*set)(sgg_config&); };
    const Case cases[] = {
        {"sgm.p2_adaptive", [](sgg_config& c) { c.sgm.p2_adaptive = 2; }},
        {"sgm.lr_check", [](sgg_config& c) { c.sgm.lr_check = 2; }},
        {"sgm.lr_check", [](sgg_config& c) { c.sgm.lr_check = -1; }},
        {"sgm.median3", [](sgg_config& c) { c.sgm.median3 = 2; }},
        {"sgm.subpixel", [](sgg_config& c) { c.sgm.subpixel = 7; }},
        {"sgm.match_left_strip", [](sgg_config& c) { c.sgm.match_left_strip = -1; }},
        {"sgbm.p2", [](sgg_config& c) { c.matcher = SGG_MATCHER_OPENCV_SGBM; c.sgbm.p1 = c.sgbm.p2 = 300; }},
    };
    for (const auto& tc : cases) {
        sgg_config c = default_config();
        tc.set(c);
        expect_error(kInvalidArgument, tc.field, [&] { validate_config(c); });
    }
    sgg_config c = default_config();
    c.matcher = SGG_MATCHER_OPENCV_SGBM;
    c.sgbm.disp12_max_diff = -1;  // documented: disables the check
    EXPECT_NO_THROW(validate_config(c));
    c = default_config();
    c.bin_inner_z = 0.05;  // documented [0.02, 2]
    EXPECT_NO_THROW(validate_config(c));
    c.mesh_scale = 1e-7;
    expect_error(kInvalidArgument, "1e-07", [&] { validate_config(c); });  // not 0.000000
}

TEST(Hardening, NarrowImagesWithOpenCvSgbmAreRefusedByTheConfig) {
    sgg_config c = default_config();
    c.matcher = SGG_MATCHER_OPENCV_SGBM;
    c.sgbm.min_disparity = 512;
    c.sgbm.num_disparities = 256;
    EXPECT_THROW(validate_config(c), Error);
    c = default_config();
    c.matcher = SGG_MATCHER_OPENCV_SGBM;
    c.width = 71;
    c.height = 231;
    c.cx = 35;
    c.cy = 115;
    expect_error(kInvalidArgument, "width", [&] { validate_config(c); });
}

TEST(Hardening, Disp12MaxDiffMinusOneSwitchesOpenCvsLeftRightCheckOff) {
    // OpenCV treats 0 and -1 as 1; the header documents -1 as "disables the check".
    const int w = 160, h = 48;
    std::mt19937 rng(5);
    std::vector<uint8_t> left(size_t(w) * h), right(left.size());
    for (auto& v : left) v = uint8_t(rng());
    for (auto& v : right) v = uint8_t(rng());  // unrelated: the check rejects much of it
    SgbmParams p;
    p.num_disparities = 32;
    p.uniqueness_ratio = 0;
    p.speckle_window_size = 0;
    auto valid = [&](int disp12) {
        p.disp12_max_diff = disp12;
        std::vector<float> d(left.size());
        sgbm_match(left.data(), w, right.data(), w, w, h, p, d.data(), w);
        size_t n = 0;
        for (float v : d) n += v > 0;
        return n;
    };
    const size_t checked = valid(1), unchecked = valid(-1);
    std::printf("valid pixels: disp12_max_diff 1: %zu, -1: %zu\n", checked, unchecked);
    EXPECT_GT(unchecked, checked);
    EXPECT_EQ(valid(0), checked);  // OpenCV's own 0 -> 1
}
