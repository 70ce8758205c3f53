#include "render/field.hpp"

#include <cmath>

namespace cinesched {

namespace {

struct Unit {
  double x, y, z;
};

Unit to_unit(const Vec3& p, const Box& d) {
  return {(double(p.x) - d.lo.x) / (double(d.hi.x) - d.lo.x),
          (double(p.y) - d.lo.y) / (double(d.hi.y) - d.lo.y),
          (double(p.z) - d.lo.z) / (double(d.hi.z) - d.lo.z)};
}

double dist2(const Unit& a, const Unit& b) {
  return (a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z);
}

// Kripke's source: the flux peaks here and the surface is densest around it.
constexpr Unit kSource{0.2, 0.3, 0.35};
constexpr double kSourceWidth = 0.2;       // Gaussian radius of the dense part, unit domain
constexpr double kBaseFrequency = 3.0;     // gyroid periods across the domain, far from the source
constexpr double kSourceFrequency = 18.0;  // gyroid periods across the domain, at the source
// The surface fills a ball centred outside the domain: its boundary is a
// gently curved cut, so the share of blocks it reaches stays near 65 % from
// 3^3 to 8^3 blocks (a ball inside the domain would reach every block of a
// coarse grid and few of a fine one).
constexpr Unit kRegionCentre{-0.45, 0.25, 0.5};
constexpr double kRegionRadius = 1.1;
constexpr double kRegionSlope = 20.0;  // how fast the field rises outside the ball

double gyroid(const Unit& q, double periods) {
  constexpr double kTwoPi = 6.28318530717958647692;
  const double x = kTwoPi * periods * q.x, y = kTwoPi * periods * q.y, z = kTwoPi * periods * q.z;
  return std::sin(x) * std::cos(y) + std::sin(y) * std::cos(z) + std::sin(z) * std::cos(x);
}

}  // namespace

float synthetic_field(const Vec3& p, const Box& domain) {
  // Kripke's isosurface is a convoluted sheet over part of the domain, densest
  // near the source. Model it as a gyroid (one connected periodic sheet, so
  // every block it reaches holds triangles) clipped to a ball, blending into a
  // finer gyroid near the source: ranks outside the ball get nothing and the
  // few ranks around the source several times the median.
  const Unit q = to_unit(p, domain);
  const double near_source = std::exp(-dist2(q, kSource) / (kSourceWidth * kSourceWidth));
  const double sheet =
      (1.0 - near_source) * gyroid(q, kBaseFrequency) + near_source * gyroid(q, kSourceFrequency);
  const double region = (std::sqrt(dist2(q, kRegionCentre)) - kRegionRadius) * kRegionSlope;
  // Smooth maximum: the intersection of {sheet < 0} and the ball, without the
  // crease a plain max would leave.
  return float(0.5 * (sheet + region + std::sqrt((sheet - region) * (sheet - region) + 0.01)));
}

float synthetic_scalar(const Vec3& p, const Box& domain) {
  const Unit q = to_unit(p, domain);
  return float(std::exp(-3.0 * std::sqrt(dist2(q, kSource) + 1e-4)));
}

}  // namespace cinesched
