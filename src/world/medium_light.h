// The emissive media as one Light (format 1.1): next-event estimation picks
// it by its importance at the shading point like any other light
// (LightSampler), and the path tracer's estimate for it is the emission
// along the sampled line (Light::isVolume).
//
// Directions: a point x from the emissive-voxel sampler
// (MediaSystem::sampleEmission: a medium by emission power, a voxel by its
// weight, a point in its dual cell) gives the direction from p to x; its
// solid-angle pdf is P_N(p, w), the integral of the volume pdf along the
// line (media/emission_line_pdf.h). Importance: an isotropic emitter of
// power P inside the bounding sphere of the emitting voxels, phi = P / 4 pi
// (the irradiance bound of a point light of intensity P / 4 pi; pbrt-v4's
// LightBounds with theta_o = pi, theta_e = pi / 2). Photons: a point of the
// photon sampler (MediaSystem::sampleEmittedPhoton: a medium by power, a
// voxel by its weight, a point in its trilinear tent) with flux
// 4 pi eps(x) / pdf(x), an isotropic direction, carrying scattered light
// only (Light::photonsScatteredOnly); aimed at specular shapes, the same
// point with a direction from the cone mixture towards them (the caustic
// pass: fire through glass into fog).
#pragma once

#include <memory>

#include "lights/light.h"

namespace murk {

class MediaSystem;

// nullptr when the media emit nothing (no emissive medium, or zero power).
std::unique_ptr<Light> makeMediumLight(const MediaSystem& media);

}  // namespace murk
