// Step 1 of the annotation (paper, section III-C): contact candidates on an object's
// surface, area-uniform over the faces that a parallel-jaw gripper closing in the image plane
// can touch, each with its exact face normal.
#pragma once

#include <cstdint>
#include <vector>

#include "annotate/annotate.hpp"
#include "core/mesh.hpp"

namespace sgg::detail {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;

// Candidate contacts of one object, structure-of-arrays for the pair loop.
struct Contacts {
    std::vector<float> px, py, pz, nx, ny, nz;
    size_t size() const { return px.size(); }
    void push(const Vec3f& p, const Vec3f& n) {
        px.push_back(p.x()); py.push_back(p.y()); pz.push_back(p.z());
        nx.push_back(n.x()); ny.push_back(n.y()); nz.push_back(n.z());
    }
    Vec3f point(size_t i) const { return {px[i], py[i], pz[i]}; }
    Vec3f normal(size_t i) const { return {nx[i], ny[i], nz[i]}; }
};

// N = p.candidates_per_object candidates from `seed`: area-uniform over the faces whose
// normal is perpendicular to the camera z-axis within p.normal_tolerance_deg (widened by
// half the bend to smooth neighbours, see annotate_contacts.cpp); points behind the camera
// are dropped.
Contacts sample_contacts(const Mesh& mesh, const AnnotateParams& p, uint64_t seed);

}  // namespace sgg::detail
