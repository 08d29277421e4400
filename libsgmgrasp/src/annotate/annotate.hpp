// Antipodal parallel-jaw grasp annotation (paper section III.2-3): contact
// candidates sampled on the object meshes, antipodal pairs by the friction-cone
// test, a reachability check of the finger volumes with Embree, and Cornell-style
// rectangles in the left image pruned to one per image tile.
#pragma once

#include <cstdint>
#include <type_traits>
#include <vector>

#include "core/camera.hpp"
#include "core/ray_scene.hpp"
#include "core/mesh.hpp"

namespace sgg::detail {

// One labelled grasp. The C header mirrors this layout as sgg_grasp.
struct Grasp {
    float center_x, center_y;  // pixels (column, row) in the left image: projected midpoint of the contacts
    float angle;               // radians, GG-CNN convention of the opening axis, in [-pi/2, pi/2)
    // Rectangle length along the opening axis, pixels: the projected distance between the
    // fingers' inner faces where the reachability check places them (see opening_margin), so
    // in metres it never exceeds gripper_max_opening.
    float opening;
    float jaw;                 // rectangle size along the jaw axis, pixels
    float antipodality;        // mean angle phi-bar between contact line and the two normals, radians
    float score;               // S = w1 * d_C + w2 * phi-bar (lower is better)
    int32_t object;            // instance id (1..K) of the grasped object
    float contact_a[3];        // contact points in the left camera frame, metres
    float contact_b[3];
};
static_assert(std::is_standard_layout_v<Grasp> && sizeof(Grasp) == 56,
              "Grasp must keep the layout of sgg_grasp");

struct AnnotateParams {
    int32_t candidates_per_object = 300;  // N contact candidates sampled per object (pairs: N^2/2)
    float friction = 0.5f;                // mu; friction cone half-angle = atan(mu)
    // A candidate's face normal must be within this angle of the image plane (i.e. perpendicular
    // to the camera z-axis), after allowing for the curvature of a tessellated surface (see .cpp).
    float normal_tolerance_deg = 15.0f;
    float line_tolerance_deg = 10.0f;     // the contact line must lie within this angle of the image plane
    float gripper_max_opening = 0.10f;    // metres, cap on the shape-derived maximum opening
    float finger_width = 0.02f;           // metres, along the jaw axis
    float finger_thickness = 0.01f;       // metres, along the opening axis
    // Clearance of the open fingers: with contacts d metres apart, each finger's inner face
    // sits c = margin * d / 2 outside its contact, at least 1 mm, and at most what keeps the
    // finger gap d + 2c within gripper_max_opening (contacts more than gripper_max_opening -
    // 2 mm apart are no grasp). The reachability check tests the fingers there, and the
    // rectangle's length is that gap projected: opening = d_px * (d + 2c) / d, which is
    // d_px * (1 + margin) unless one of the two bounds applies.
    float opening_margin = 0.2f;
    // Jaw size as a fraction of the rectangle's opening (GG-CNN draws predictions with jaw =
    // opening / 2, so 0.5 keeps labels and predictions the same shape for the IoU test).
    float jaw_fraction = 0.5f;
    int32_t tiles_x = 16, tiles_y = 12;   // pruning tiles over the image: at most one centre per tile
    // S = weight_distance * d_C + weight_antipodality * phi-bar, with d_C in pixels of the left
    // image (distance of the rectangle centre to the object's projected centre of mass) and
    // phi-bar in radians: with the defaults 10 px off-centre cost as much as 0.1 rad.
    float weight_distance = 0.01f;        // per pixel
    float weight_antipodality = 1.0f;     // per radian
    int32_t max_grasps = 128;             // hard cap per sample (the lowest scores are kept)
    // Metres, in [0, gripper_max_opening): contacts closer than this are no grasp. Pinching a
    // mug's or vase's wall or rim (1.5-6 mm in the procedural families) is not a grasp a
    // parallel-jaw gripper can close on reliably, and the sensor cannot show it either: at the
    // 0.3-0.8 m working distance 6 mm is 4-11 px, under the 9x7 census window SGM matches with,
    // so GG-CNN's width target would be fitted to structure the depth image blurs away. 6 mm
    // still keeps pens and rods (>= 8 mm) and most allen keys (3-8 mm across flats) graspable.
    float min_opening = 0.006f;
};

// The inclusive range of each interval field, written once: the stage's validator and the
// config table under "annotation." (config.cpp: sgg_config_validate, sgg_config_field_*) both expand this list.
// Rules between fields or on steps stay in the validator.
#define SGG_ANNOTATE_BOUNDS(X)                                                             \
    X(candidates_per_object, 2, 4096) X(friction, 1e-3, 10.0)                              \
    X(normal_tolerance_deg, 0.0, 90.0) X(line_tolerance_deg, 0.0, 90.0)                    \
    X(gripper_max_opening, 1e-3, 2.0) X(finger_width, 1e-4, 0.5) X(finger_thickness, 1e-4, 0.5) \
    X(opening_margin, 0.0, 4.0) X(jaw_fraction, 0.01, 4.0) X(tiles_x, 1, 4096)             \
    X(tiles_y, 1, 4096) X(weight_distance, 0.0, 1e3) X(weight_antipodality, 0.0, 1e3)     \
    X(max_grasps, 1, 1 << 20)

// Throws Error(kInvalidArgument, "annotation.<field> = v is out of range [lo, hi]"), the
// field named as in sgg_config: the SGG_ANNOTATE_BOUNDS ranges, then
// 0 <= min_opening < gripper_max_opening.
void validate_annotate_params(const AnnotateParams& p);

// The fingers never touch the surface before closing, whatever opening_margin says.
constexpr float kMinFingerClearance = 0.001f;

// How far outside each contact the fingers' inner faces stand for contacts `distance` apart:
// opening_margin * distance / 2, at least kMinFingerClearance, at most what the gripper's
// maximum opening leaves on each side. Negative when not even kMinFingerClearance fits: the
// gripper cannot take the pair.
float finger_clearance(float distance, const AnnotateParams& p);

struct AnnotateObject {
    const Mesh* mesh;      // closed, outward-oriented, already in the LEFT CAMERA frame
    int32_t instance_id;   // 1..254, as in the scene and the mask
};

struct AnnotateInput {
    Intrinsics intrinsics;
    std::vector<AnnotateObject> objects;
    // Committed; ALL geometry (objects, support plane, bin) in the left camera frame.
    const EmbreeScene* scene = nullptr;
    // Instance mask, intrinsics.width x height, row-major (0 background/support, k object, 255 bin);
    // a rectangle whose jaws cover a pixel of another object or of the bin is dropped.
    const uint8_t* mask = nullptr;
};

struct ViewScene;  // render/view_scene.hpp

// The annotator's input for a view the renderer drew (render/view_scene.hpp): object i is
// instance i + 1; `view` and `mask` must outlive it.
AnnotateInput annotate_input(const ViewScene& view, const Intrinsics& intrinsics, const uint8_t* mask);

// Grasps of all objects, sorted by ascending score, at most one centre per tile and at most
// p.max_grasps. Deterministic in (input, p, seed); single-threaded.
std::vector<Grasp> annotate_grasps(const AnnotateInput& in, const AnnotateParams& p,
                                   uint64_t seed);

// GG-CNN's angle of an image edge (dx, dy) with y down: (atan2(-dy, dx) + pi/2) mod pi - pi/2,
// in [-pi/2, pi/2); positive = anticlockwise as seen in the image.
float grasp_angle(double dx, double dy);

}  // namespace sgg::detail
