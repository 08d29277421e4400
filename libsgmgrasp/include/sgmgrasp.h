/*
 * sgmgrasp.h — the C ABI of libsgmgrasp.
 *
 * For a configuration and a 64-bit seed, libsgmgrasp builds a scene (procedural
 * objects or mesh files dropped with ODE onto a plane or into a bin), renders the
 * rectified stereo pair a random-dot-projector stereo sensor sees (Embree), runs
 * Semi-Global Matching to get the depth image the sensor would deliver
 * (z = b*f/D, 0 where unmatched) and annotates antipodal parallel-jaw grasps as
 * Cornell-style rectangles. The same (config, seed) gives the same bytes on any
 * thread count.
 *
 * Conventions
 *  - Every fallible function returns an int: SGG_OK (0) or a negative sgg_status.
 *    Each handle keeps a message for its last failure (sgg_ctx_last_error, ...);
 *    constructors report through sgg_last_error(), a per-thread message.
 *  - Handles are opaque, created by *_new and released by *_free; *_free(NULL)
 *    is a no-op.
 *  - Pointers passed in are borrowed for the duration of the call only, unless
 *    stated otherwise. Buffers returned through sgg_image/sgg_grasp pointers are
 *    owned by the sample and valid until the sample is generated into again or
 *    freed.
 *  - Images are row-major, top row first, with an explicit stride in bytes.
 *  - Frames: camera frame as in OpenCV (x right, y down, z along the optical
 *    axis); world frame z up, the support plane at z = 0. Poses are 4x4
 *    row-major doubles mapping the named frame's coordinates to the parent's.
 */
#ifndef SGMGRASP_H_INCLUDED
#define SGMGRASP_H_INCLUDED

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#  if defined(SGG_BUILDING)
#    define SGG_API __declspec(dllexport)
#  else
#    define SGG_API __declspec(dllimport)
#  endif
#elif defined(SGG_BUILDING)
#  define SGG_API __attribute__((visibility("default")))
#else
#  define SGG_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

#define SGG_VERSION_MAJOR 0
#define SGG_VERSION_MINOR 3
#define SGG_VERSION_PATCH 0
#define SGG_VERSION_NUMBER (SGG_VERSION_MAJOR * 10000 + SGG_VERSION_MINOR * 100 + SGG_VERSION_PATCH)
#define SGG_VERSION_STRING "0.3.0"

/* Largest accepted image side and pixel count (documented limits). */
#define SGG_MAX_IMAGE_SIDE 4096
#define SGG_MAX_IMAGE_PIXELS 16777216
#define SGG_MAX_OBJECTS 16
#define SGG_MAX_THREADS 256

/* ---- status codes: values are pinned and never renumbered ---- */
enum sgg_status {
    SGG_OK = 0,
    SGG_EINVAL = -1,       /* a config value or argument out of its range (message names it) */
    SGG_ENOMEM = -2,       /* allocation failed */
    SGG_EIO = -3,          /* a file or directory missing or unreadable (message names it) */
    SGG_EMESH = -4,        /* a mesh that is corrupt, empty or degenerate (message names the file) */
    SGG_ESTATE = -5,       /* a call out of order, e.g. reading a sample never generated */
    SGG_ENULL = -6,        /* a NULL handle or pointer where one is required */
    SGG_EUNSUPPORTED = -7, /* a feature this build does not provide */
    SGG_EPHYSICS = -8,     /* the drop simulation diverged */
    SGG_EINTERNAL = -99    /* a bug: please report with the message */
};

/* ---- enumerations (passed as int32_t) ---- */
/* Sensor presets (sgg_config_set_sensor; values and their sources in docs/sensor.md): Roboception
 * rc_visard 65 and 160 at 640 x 480; Intel RealSense D415 at 1280 x 720 and D435 at its default
 * 848 x 480, their infrared stereo pairs. */
enum sgg_sensor {
    SGG_SENSOR_RC_VISARD65 = 0,
    SGG_SENSOR_RC_VISARD160 = 1,
    SGG_SENSOR_REALSENSE_D415 = 2,
    SGG_SENSOR_REALSENSE_D435 = 3
};
/* Where objects come from: procedural families (family_mask), the meshes of mesh_dir, or
 * a mix in which each object draws one of families, random objects and meshes with the
 * source_weight_* fields. */
enum sgg_object_source { SGG_OBJECTS_PROCEDURAL = 0, SGG_OBJECTS_MESH_DIR = 1, SGG_OBJECTS_MIXED = 2 };
enum sgg_matcher_kind { SGG_MATCHER_NONE = 0, SGG_MATCHER_SGM = 1, SGG_MATCHER_OPENCV_SGBM = 2 };
enum sgg_sgbm_mode { SGG_SGBM_MODE_SGBM = 0, SGG_SGBM_MODE_HH = 1, SGG_SGBM_MODE_SGBM_3WAY = 2, SGG_SGBM_MODE_HH4 = 3 };
enum sgg_image_kind {
    SGG_IMAGE_LEFT = 0,      /* uint8, W x H, rectified left (reference) image */
    SGG_IMAGE_RIGHT = 1,     /* uint8, W x H, rectified right image */
    SGG_IMAGE_DEPTH_GT = 2,  /* float32 metres, z along the optical axis, 0 where nothing is hit */
    SGG_IMAGE_MASK = 3,      /* uint8 instance mask: SGG_MASK_SUPPORT, 1..K object, SGG_MASK_BIN */
    SGG_IMAGE_DISPARITY = 4, /* float32 pixels, 0 = invalid (only with a matcher) */
    SGG_IMAGE_DEPTH = 5,     /* float32 metres, z = b*f/D, 0 where unmatched (only with a matcher) */
    SGG_IMAGE_CONFIDENCE = 6, /* float32 in [0, 1], 0 where invalid (only with SGG_MATCHER_SGM) */
    /* The colour camera's (only with colour.enabled = 1), colour.width x colour.height: */
    SGG_IMAGE_COLOUR = 7,     /* SGG_FORMAT_RGB8: the colour image, lit by the room light, without the dots */
    SGG_IMAGE_COLOUR_DEPTH_GT = 8, /* float32 metres along the colour camera's axis, 0 where nothing is hit */
    SGG_IMAGE_DEPTH_REGISTERED = 9 /* float32 metres: SGG_IMAGE_DEPTH registered to the colour camera
                                      (librealsense's align to colour), 0 where no matched pixel lands
                                      (only with a matcher) */
};
/* Values of SGG_IMAGE_MASK besides the object instances 1..K (K <= SGG_MAX_OBJECTS). */
enum sgg_mask_value {
    SGG_MASK_SUPPORT = 0,    /* the support: the plane, or the bin floor */
    SGG_MASK_BIN = 255       /* the bin walls, which grasps keep their jaws clear of */
};
enum sgg_pixel_format {
    SGG_FORMAT_U8 = 0,
    SGG_FORMAT_F32 = 1,
    SGG_FORMAT_RGB8 = 2      /* 3 bytes a pixel, red first (sRGB-like: the square root of the linear value) */
};
enum sgg_shape_category {
    SGG_SHAPE_THIN = 0, SGG_SHAPE_SPHERICAL = 1, SGG_SHAPE_CYLINDRICAL = 2,
    SGG_SHAPE_POLYHEDRAL = 3, SGG_SHAPE_BULKY = 4, SGG_SHAPE_TOOL = 5,
    SGG_SHAPE_RANDOM = 6     /* the random objects (SGG_FAMILY_RANDOM_CONVEX) */
};
/* Family ids 0 .. SGG_SHAPE_FAMILY_COUNT - 1 are the shape families (stand-ins for the
 * paper's rc_49 objects) that family splits divide. SGG_FAMILY_RANDOM_CONVEX is the
 * random objects, unions of 2-6 random convex pieces 3-20 cm across (Tobin et al. 2018),
 * a training family that no split holds out; sgg_family_count() counts both. */
#define SGG_SHAPE_FAMILY_COUNT 49
#define SGG_FAMILY_RANDOM_CONVEX 49

/* ---- Semi-Global Matching parameters (our matcher) ----
 * paths = 5 (the default, OpenCV SGBM's set) and 3 (SGBM_3WAY's set) are one top-down
 * sweep each; 8 is a little more accurate at about 1.7x the time of 5 (docs/sgm.md).
 * Peak working memory: about 2 bytes per pixel per disparity
 * of the image stripes in flight (one stripe of ~120 rows per thread) with 4, 8 or 16
 * paths; 3 and 5 paths need no stored sum (a few MB). */
typedef struct sgg_sgm_params {
    int32_t min_disparity;      /* [0, 512] */
    int32_t num_disparities;    /* multiple of 16 in [16, 256] */
    int32_t census_width;       /* odd, [5, 9] */
    int32_t census_height;      /* odd, [5, 7] */
    float bt_weight;            /* [0, 4]: weight of a Birchfield-Tomasi term added to the census cost; 0 = off */
    int32_t paths;              /* 3 (SGBM_3WAY's set), 4, 5 (SGBM's set), 8 or 16; 3 and 5: one sweep */
    int32_t p1;                 /* small-step penalty, [1, 192], in census-bit units */
    int32_t p2;                 /* large-step penalty, [p1, 192] */
    int32_t p2_adaptive;        /* 0/1: divide P2 by the intensity gradient (never below P1) */
    float uniqueness_ratio;     /* [0, 0.5]: best cost must beat the second best by this fraction */
    int32_t lr_check;           /* 0/1: left-right consistency check */
    int32_t lr_max_diff;        /* [0, 16] pixels */
    int32_t segment_min_size;   /* remove connected segments smaller than this many pixels, [0, 1e6]; 0 = off */
    float segment_max_diff;     /* disparity step that still connects neighbours, [0, 16] */
    int32_t median3;            /* 0/1: 3x3 median over the valid pixels of each window; it also
                                   fills an invalid pixel whose window has >= 5 valid ones */
    int32_t subpixel;           /* 0/1: equiangular (V-shaped) sub-pixel fit */
    int32_t match_left_strip;   /* 0: the left strip the right camera cannot see stays invalid; 1: matched with the reduced range */
} sgg_sgm_params;

/* ---- OpenCV StereoSGBM parameters (alternative sensor model and baseline) ---- */
typedef struct sgg_sgbm_params {
    int32_t mode;               /* enum sgg_sgbm_mode */
    int32_t min_disparity;      /* [0, 512] */
    int32_t num_disparities;    /* multiple of 16 in [16, 256]; width must exceed min_disparity + num_disparities */
    int32_t block_size;         /* odd, [1, 11] */
    int32_t p1;                 /* OpenCV scale (8*cn*bs^2 style), [1, 16383] */
    int32_t p2;                 /* [2, 16384], p2 > p1 */
    int32_t disp12_max_diff;    /* [-1, 16]; -1 disables the left-right check */
    int32_t pre_filter_cap;     /* [1, 63] */
    int32_t uniqueness_ratio;   /* percent, [0, 50] */
    int32_t speckle_window_size;/* [0, 1000000]; 0 = off */
    int32_t speckle_range;      /* [1, 16] */
} sgg_sgbm_params;

/* ---- grasp annotation parameters ---- */
typedef struct sgg_annotate_params {
    int32_t candidates_per_object; /* contact candidates N sampled per object, [2, 4096] */
    float friction;                /* mu; friction cone half-angle atan(mu), [0.001, 10] */
    float normal_tolerance_deg;    /* normals perpendicular to the camera z-axis within this, [0, 90] */
    float line_tolerance_deg;      /* contact line within this angle of the image plane, [0, 90] */
    float gripper_max_opening;     /* metres, [0.001, 2] */
    float finger_width;            /* metres, along the jaw axis, [1e-4, 0.5] */
    float finger_thickness;        /* metres, along the opening axis, [1e-4, 0.5] */
    float opening_margin;          /* [0, 4]: each open finger's inner face sits margin x d / 2 outside
                                      its contact (d: contact distance), at least 1 mm, the finger
                                      gap d + 2 x that within gripper_max_opening */
    float jaw_fraction;            /* [0.01, 4]: jaw = fraction x opening (0.5: GG-CNN's drawing) */
    int32_t tiles_x, tiles_y;      /* pruning tiles, [1, 4096] */
    float weight_distance;         /* w1, [0, 1000] */
    float weight_antipodality;     /* w2, [0, 1000] */
    int32_t max_grasps;            /* per sample, [1, 1048576] */
    float min_opening;             /* metres, [0, gripper_max_opening): closer contacts are no grasp */
} sgg_annotate_params;

/* ---- the colour camera (sgg_config.colour) ----
 * A separate RGB camera, as on a RealSense, or the left camera itself in colour, as on an
 * rc_visard colour model: the same scene from its own pose and intrinsics, behind an IR-cut
 * filter (the projector's dots do not reach it), lit by the room light and the ambient light,
 * with each object's and the support's colour drawn from the seed (dark and shiny materials
 * stay dark and shiny). Its axes are those of the left camera (a rectified head; a device's
 * calibrated rotation of a fraction of a degree is not modelled). Off, it costs nothing and
 * every other image keeps its bytes. Values and sources of the presets: docs/sensor.md. */
typedef struct sgg_colour_params {
    int32_t enabled;            /* 0/1: render SGG_IMAGE_COLOUR and register the depth to it */
    int32_t width, height;      /* [16, SGG_MAX_IMAGE_SIDE], or both 0: the left camera's image
                                   (width, height, focal_px, cx and cy of the config) */
    double focal_px;            /* fx = fy, [1, 100000] (with width = 0: not read) */
    double cx, cy;              /* principal point, pixels, inside the image (with width = 0: not read) */
    double offset_x_m, offset_y_m, offset_z_m; /* its centre in the left camera frame, [-1, 1] (with
                                   width = 0: not read, the centre is the left camera's) */
    double ambient;             /* [0, 10]: the room's diffuse light (the IR images' is `ambient`) */
    double room_light_power;    /* [0, 100]: irradiance of the room light (the one above and beside
                                   the camera, as second_light's) at 0.5 m, relative */
    double exposure;            /* [0.01, 100]: linear radiance to full scale (255); the shot and read
                                   noise are the config's, in linear digital numbers */
} sgg_colour_params;

/*
 * Configuration: a sized struct. Always fill it with sgg_config_init() (which
 * sets struct_size and every default), then change fields. Every field is
 * range-checked by sgg_ctx_new / sgg_config_validate; a bad value gives
 * SGG_EINVAL with a message naming the field and its range.
 * The struct only grows at its end, and struct_size says how much of it the caller has:
 * every function that takes an sgg_config reads (and sgg_config_set_sensor writes) only
 * those bytes, and gives the fields after them their defaults.
 */
typedef struct sgg_config {
    size_t struct_size;            /* sizeof(sgg_config), set by sgg_config_init */

    /* camera (sgg_config_set_sensor applies a preset to these) */
    int32_t width, height;         /* [16, SGG_MAX_IMAGE_SIDE], width*height <= SGG_MAX_IMAGE_PIXELS */
    double focal_px;               /* fx = fy, [1, 100000] */
    double cx, cy;                 /* principal point, pixels, inside the image */
    double baseline_m;             /* [0.001, 2] */

    /* scene */
    int32_t min_objects, max_objects;  /* 1 <= min <= max <= SGG_MAX_OBJECTS */
    int32_t object_source;         /* enum sgg_object_source */
    uint64_t family_mask;          /* procedural families allowed (bit i = family i), nonzero, < 2^50;
                                      default: the 49 shape families (bits 0..48) */
    int32_t procedural_detail;     /* segments around a circle, [8, 128] */
    const char* mesh_dir;          /* with SGG_OBJECTS_MESH_DIR, or SGG_OBJECTS_MIXED and source_weight_meshes > 0:
                                      a folder, or several separated by ':' (their files in that order);
                                      copied by sgg_ctx_new */
    /* SGG_OBJECTS_MIXED: each object's source is drawn with these relative weights (sum > 0) */
    double source_weight_families; /* a family of family_mask, [0, 1000000] */
    double source_weight_random;   /* a random object (SGG_FAMILY_RANDOM_CONVEX), [0, 1000000] */
    double source_weight_meshes;   /* a mesh of mesh_dir, [0, 1000000] */
    double mesh_scale;             /* file units to metres (0.001 for mm), [1e-6, 1000] */
    double mesh_normalize_size;    /* > 0: scale each mesh so its largest dimension is this (m); 0 = off; [0, 1] */
    int32_t use_bin;               /* 0: support plane; 1: drop into a load carrier */
    double bin_inner_x, bin_inner_y; /* inner size of the bin, metres, [0.1, 2] */
    double bin_inner_z;            /* inner height of the bin, metres, [0.02, 2] */
    double bin_wall;               /* wall thickness, [0.002, 0.1] */
    int32_t views_per_scene;       /* [1, 1024]; see sgg_ctx_generate */
    double support_albedo_min, support_albedo_max; /* [0, 1] */

    /* physics */
    double drop_height_min, drop_height_max;  /* height of the lowest point above the support, [0, 1] m */
    double physics_step_s;         /* [1e-4, 0.02] */
    double physics_time_limit_s;   /* [0.01, 30] */
    double rest_linear_velocity;   /* m/s, [1e-5, 1] */
    double rest_angular_velocity;  /* rad/s, [1e-5, 10]; at rest: every body below both for 12
                                      steps, or within both times 0.25 s of its pose at a 0.25 s
                                      window's start throughout that window (docs/drop.md) */

    /* camera pose */
    double camera_distance_min, camera_distance_max;  /* [0.1, 3] m, to the aim point on the support */
    double camera_tilt_max_deg;    /* [0, 80], from vertical; plane scenes */
    double camera_tilt_max_bin_deg;/* [0, 80]; bin scenes */
    double camera_aim_jitter_m;    /* [0, 0.5] */

    /* lighting and materials */
    double projector_power;        /* [0, 100]: irradiance of a lit dot at 0.5 m, relative */
    double projector_fill;         /* [0.05, 0.95]: fraction of the pattern that is lit */
    double projector_dot_px;       /* [0.5, 16]: size of a pattern dot in camera pixels at 0.5 m */
    double projector_offset_m;     /* [-2, 2]: projector x position in the left camera frame (default baseline/2) */
    uint64_t projector_pattern_seed; /* the pattern is fixed per device, like a real projector */
    double ambient;                /* [0, 10] */
    int32_t second_light;          /* 0/1 */
    double second_light_power;     /* [0, 100] */
    double dark_probability;       /* [0, 1]: chance an object gets a dark albedo */
    double shiny_probability;      /* [0, 1]: chance an object gets a strong specular lobe */

    /* sensor */
    double exposure;               /* [0.01, 100]: radiance to 8-bit digital numbers (x 255) at 0.5 m camera height;
                                      scaled with the squared height, like the sensor's auto exposure */
    double gain;                   /* [0.1, 16] */
    double shot_noise;             /* [0, 10]: shot noise std = shot_noise * sqrt(signal in DN), before gain */
    double read_noise;             /* [0, 50]: std in DN */
    int32_t supersampling;         /* [1, 4]: rays per pixel side */

    /* stages */
    int32_t threads;               /* [1, SGG_MAX_THREADS]; 1 = no threads */
    int32_t matcher;               /* enum sgg_matcher_kind */
    sgg_sgm_params sgm;
    sgg_sgbm_params sgbm;
    int32_t annotate;              /* 0/1 */
    sgg_annotate_params annotation;
    int32_t skip_views_without_grasps; /* 0/1: with annotate = 1, a view whose annotation finds no grasp gets
                                      only what the annotation reads (depth_gt, mask, objects): its stereo pair is
                                      neither shaded nor matched (left, right, disparity, depth and confidence are
                                      SGG_ESTATE), for streams that discard such views; every other view keeps its
                                      bytes. Default 0 */

    /* added in 0.3.0; a caller built against 0.1.0's or 0.2.0's header holds the struct up
       to here (struct_size = offsetof(sgg_config, colour)), and gets these defaults */
    sgg_colour_params colour;      /* the colour camera: off by default */
} sgg_config;

/* A borrowed view of one sample image. */
typedef struct sgg_image {
    const void* data;
    int32_t width, height;
    int64_t stride_bytes;
    int32_t format;                /* enum sgg_pixel_format */
} sgg_image;

/* One grasp rectangle (GG-CNN conventions, docs/conventions.md). */
typedef struct sgg_grasp {
    float center_x, center_y;      /* pixels (column, row) in the left image */
    float angle;                   /* radians, opening axis, GG-CNN convention, [-pi/2, pi/2) */
    float opening;                 /* pixels along the opening axis (GG-CNN GraspRectangle.length):
                                      the projected finger gap, <= gripper_max_opening in metres */
    float jaw;                     /* pixels along the jaw axis (GG-CNN GraspRectangle.width) */
    float antipodality;            /* mean contact-line/normal angle, radians */
    float score;                   /* S = w1*d_C + w2*antipodality, lower is better */
    int32_t object;                /* instance id 1..K */
    float contact_a[3];            /* contact points, left camera frame, metres */
    float contact_b[3];
} sgg_grasp;

typedef struct sgg_object_info {
    int32_t instance;              /* value in the mask, 1..K */
    int32_t family_id;             /* procedural family, or mesh file index when source is SGG_OBJECTS_MESH_DIR */
    int32_t source;                /* SGG_OBJECTS_PROCEDURAL (random objects included) or SGG_OBJECTS_MESH_DIR */
    float params[8];               /* family parameters (procedural), or scale and size (mesh) */
    double pose_world[16];         /* world_from_object */
    double pose_camera[16];        /* left_camera_from_object */
    uint32_t triangle_count;
    int32_t material_dark, material_shiny; /* 0/1 */
    float albedo, specular, specular_exponent;
} sgg_object_info;

typedef struct sgg_sample_info {
    uint64_t seed;
    uint64_t scene_index;          /* seed / views_per_scene */
    uint32_t view_index;           /* seed % views_per_scene */
    int32_t width, height;
    double fx, fy, cx, cy, baseline_m;
    double camera_pose[16];        /* world_from_left_camera */
    uint32_t object_count;
    uint32_t grasp_count;
    int32_t physics_settled;       /* 1 if at rest before the time limit and no object left
                                      more than 1 mm above what supports it (docs/drop.md) */
    /* per-stage wall times of the last generation, milliseconds (physics 0 when the scene was reused,
       or dropped ahead on another thread while the previous sample was made; with 2+ threads the
       annotation overlaps the render's shading and the match) */
    double ms_scene, ms_physics, ms_render, ms_match, ms_annotate, ms_total;
} sgg_sample_info;

/* Thread safety: an sgg_ctx, sgg_sample or sgg_matcher must not be used by two
 * threads at once; different handles may be used concurrently from different
 * threads. The process-wide state the library touches is guarded: ODE's global
 * random generator is reseeded per drop under a lock (drops of different contexts
 * take turns), and SGG_MATCHER_OPENCV_SGBM sets OpenCV's process-wide thread count for
 * the duration of each match and restores it after (an OpenCV user in the same
 * process sees it meanwhile). */
typedef struct sgg_ctx sgg_ctx;
typedef struct sgg_sample sgg_sample;
typedef struct sgg_matcher sgg_matcher;

/* ---- version and errors ---- */
SGG_API
uint32_t sgg_version_number(void);
SGG_API
const char* sgg_version_string(void);
SGG_API
const char* sgg_status_str(int status);
/* Message of the last failed constructor or sgg_config_* call on this thread ("" if none). */
SGG_API
const char* sgg_last_error(void);

/* ---- configuration ---- */
/* Fills *config with every default, struct_size included. `struct_size` is sizeof(sgg_config)
 * as the caller was compiled: this library's, or an earlier version's (0.1.0 and 0.2.0:
 * offsetof(sgg_config, colour)), of which only that many bytes are written. Any other size (a
 * caller built against a later header) writes nothing and gives SGG_EINVAL, so no call writes
 * past the caller's struct. C and C++ call it through the sgg_config_init macro below;
 * bindings that cannot expand macros (cffi, cgo, bindgen) pass their own sizeof. */
SGG_API
int sgg_config_init_sized(sgg_config* config, size_t struct_size);
/* The 0.1.0 entry point, kept exported for binaries linked against it: it cannot learn the
 * caller's size, and only a binary built against 0.1.0's header calls it (this header's
 * sgg_config_init is the macro below), so it fills 0.1.0's struct: as
 * sgg_config_init_sized(config, offsetof(sgg_config, colour)). Sources reach it only as
 * (sgg_config_init)(&config); the macro is the call to write. */
SGG_API
int sgg_config_init(sgg_config* config);
#define sgg_config_init(config) sgg_config_init_sized((config), sizeof(sgg_config))
/* Applies a sensor preset (enum sgg_sensor): image size, focal length, principal point, baseline
 * and projector position, and the colour camera's intrinsics and position (colour.enabled is
 * left as it is); a RealSense preset also sets the projector's dots and the matcher to the
 * device's (census 7 x 7). SGG_EINVAL, naming the value, for one that is not a preset. */
SGG_API
int sgg_config_set_sensor(sgg_config* config, int32_t sensor);
/* Checks every field; on failure the message is in sgg_last_error(). */
SGG_API
int sgg_config_validate(const sgg_config* config);

/* The parameter table validation is generated from: one row per range-checked
 * numeric field, named as in the struct ("width", "sgm.p1", "annotation.friction").
 * sgg_config_field_name: the name of row `index` in [0, sgg_config_field_count()),
 * NULL outside. sgg_config_field_bounds: the inclusive bounds of a field, and its
 * default (any pointer may be NULL); SGG_EINVAL for an unknown name. Fields with
 * further rules (cx < width, max >= min, p2 > p1, odd sizes, multiples of 16)
 * report the widest static bounds; sgg_config_validate applies the rest. */
SGG_API
int32_t sgg_config_field_count(void);
SGG_API
const char* sgg_config_field_name(int32_t index);
SGG_API
int sgg_config_field_bounds(const char* name, double* min, double* max, double* default_value);

/* ---- procedural families ---- */
SGG_API
int32_t sgg_family_count(void);
/* Static strings; NULL for an id out of range. */
SGG_API
const char* sgg_family_name(int32_t family_id);
/* enum sgg_shape_category, or SGG_EINVAL for an id out of range. */
SGG_API
int32_t sgg_family_category(int32_t family_id);

/* ---- generation context ---- */
/* Validates and copies the config (mesh_dir included); when it uses meshes,
 * loads every mesh file now, so a broken file is reported here. NULL on failure,
 * with *status (if not NULL) and sgg_last_error() set. */
SGG_API
sgg_ctx* sgg_ctx_new(const sgg_config* config, int* status);
SGG_API
void sgg_ctx_free(sgg_ctx* ctx);
SGG_API
const char* sgg_ctx_last_error(const sgg_ctx* ctx);
/* Warnings about what sgg_ctx_new loaded, one per line ("" if none): a mesh so
 * large that its units are probably not metres (see mesh_scale), a flat mesh
 * with no thickness to grasp. Valid until the context is freed. */
SGG_API
const char* sgg_ctx_warnings(const sgg_ctx* ctx);
/* Number of mesh files loaded (0 for procedural objects). */
SGG_API
int32_t sgg_ctx_mesh_count(const sgg_ctx* ctx);

/* Generates the sample of `seed` into `sample`. With views_per_scene = V, seeds
 * with the same seed / V share one dropped scene and differ in the viewpoint
 * (seed % V); the context caches the last scene, so consecutive views skip the
 * physics. The result depends only on (config, seed). */
SGG_API
int sgg_ctx_generate(sgg_ctx* ctx, uint64_t seed, sgg_sample* sample);
/* Generates the sample of seeds[i] into samples[i] for i < count, each byte for byte
 * as sgg_ctx_generate(ctx, seeds[i], samples[i]) would, up to config.threads samples at
 * once (each on one thread). Throughput: one sample's stages use a second thread poorly
 * (the drop and the annotation are serial), separate samples use every core. The first
 * call with config.threads > 1 builds the lanes (a matcher and Embree device each, the
 * meshes shared), which live until sgg_ctx_free. count 0 does nothing. SGG_ENULL for NULL
 * seeds or samples (count > 0) or a NULL entry, SGG_EINVAL for a sample given twice; on
 * any failure every sample of the batch is left ungenerated. */
SGG_API
int sgg_ctx_generate_batch(sgg_ctx* ctx, const uint64_t* seeds, uint32_t count, sgg_sample* const* samples);

/* ---- samples ---- */
/* A sample owns everything it gives out (images, objects, grasps, warnings, and the
 * view's geometry that sgg_sample_finger_test reads): it stays valid after the context
 * that generated it is freed, and every accessor answers as it did before sgg_ctx_free. */
SGG_API
sgg_sample* sgg_sample_new(void);
SGG_API
void sgg_sample_free(sgg_sample* sample);
SGG_API
const char* sgg_sample_last_error(const sgg_sample* sample);
/* Warnings of the generation of this sample, one per line ("" if none): the
 * messages of the physics engine (which never writes to stderr). Valid until the
 * sample is generated into again or freed. */
SGG_API
const char* sgg_sample_warnings(const sgg_sample* sample);
SGG_API
int sgg_sample_info_get(const sgg_sample* sample, sgg_sample_info* info);
/* Borrowed view of one image (enum sgg_image_kind). */
SGG_API
int sgg_sample_image(const sgg_sample* sample, int32_t kind, sgg_image* image);
SGG_API
int sgg_sample_object(const sgg_sample* sample, uint32_t index, sgg_object_info* info);
/* The colour camera of the sample (with colour.enabled, else SGG_ESTATE): its image size,
 * intrinsics (fx, fy, cx, cy, pixels) and its centre in the left camera frame (metres; its
 * axes are the left camera's). Any pointer may be NULL. */
SGG_API
int sgg_sample_colour_camera(const sgg_sample* sample, int32_t* width, int32_t* height, double intrinsics[4],
                             double position_m[3]);
/* *grasps points to *count contiguous sgg_grasp, owned by the sample. */
SGG_API
int sgg_sample_grasps(const sgg_sample* sample, const sgg_grasp** grasps, uint32_t* count);

/* The annotator's finger test (its step 3) for any grasp rectangle in the sample's left image,
 * a network's prediction for one: the fingers (annotation.finger_width across,
 * annotation.finger_thickness along the opening axis) have their inner faces at the
 * rectangle's two ends, centre +- opening / 2 along angle, back-projected at camera depth
 * depth_m (metres; 0: the ground-truth depth at the centre pixel, the surface under the
 * gripper's centre), and each descends along the camera's z from above everything to that
 * depth. Only center_x, center_y, angle and opening are read. *clear = 1 when neither finger
 * meets anything; else 0, and *blocker (if not NULL) = the mask value of what a finger meets:
 * an object instance 1..K (the grasped object's own overhang included), SGG_MASK_BIN or
 * SGG_MASK_SUPPORT (0 when clear). SGG_EINVAL for a centre outside the image, an angle or
 * opening that is not finite and positive, a negative depth_m, or depth_m = 0 where the
 * ground truth sees nothing. A labelled grasp tested at its shallower contact's depth meets
 * no other object, wall or support; a few graze their own object (a rectangle cannot carry
 * the tilt of the contact line, and a thin object leaves the fingers 1 mm of room). */
SGG_API
int sgg_sample_finger_test(const sgg_sample* sample, const sgg_grasp* grasp, float depth_m,
                           int32_t* clear, int32_t* blocker);

/* ---- the matcher on its own, for any rectified 8-bit pair ---- */
/* Uses config->matcher (SGM or OpenCV SGBM), config->sgm / config->sgbm and
 * config->threads; other fields are validated too. */
SGG_API
sgg_matcher* sgg_matcher_new(const sgg_config* config, int* status);
SGG_API
void sgg_matcher_free(sgg_matcher* matcher);
SGG_API
const char* sgg_matcher_last_error(const sgg_matcher* matcher);
/* left/right: uint8, width x height, strides in bytes (>= width). disparity:
 * float32 output, stride in bytes (>= 4*width), 0 = invalid. confidence may be
 * NULL. All buffers are borrowed for the call. */
SGG_API
int sgg_matcher_compute(sgg_matcher* matcher, const uint8_t* left, int64_t left_stride,
                        const uint8_t* right, int64_t right_stride, int32_t width, int32_t height,
                        float* disparity, int64_t disparity_stride, float* confidence,
                        int64_t confidence_stride);

#ifdef __cplusplus
}
#endif

#endif /* SGMGRASP_H_INCLUDED */
