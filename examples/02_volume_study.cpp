// How accurate is the service-area volume? A refinement study of the (x, rho^2) midpoint rule and an
// independent Monte Carlo estimate whose membership comes from the limits themselves (check_limits),
// at one tilt and, sampling tilts at two spacings, over every tilt.
//   build/bin/example_02_volume_study [samples]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "tripod/workspace.hpp"

using namespace tripod;

int main(int argc, char** argv) {
  const int samples = argc > 1 ? std::atoi(argv[1]) : 400000;
  const Robot r = *make_robot(paper_spec());
  std::printf("refinement study, over every tilt (paper robot, hinge limits on)\n");
  std::printf("%6s %14s %12s %10s\n", "n", "volume [m^3]", "change", "time [s]");
  double prev = 0;
  for (int n : {32, 64, 128, 256, 512, 1024, 2048}) {
    const auto t0 = std::chrono::steady_clock::now();
    const double v = volume_at(r, std::nullopt, n);
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("%6d %14.7f %12.2e %10.3f\n", n, v, prev ? v - prev : 0.0, dt);
    prev = v;
  }
  const VolumeResult vr = volume(r);
  std::printf("default volume(): %.6f m^3, error estimate %.2e m^3 (%.4f %%)\n", vr.volume, vr.error_estimate,
              100 * vr.error_estimate / vr.volume);

  // Monte Carlo over every tilt: inside when the limits hold at one of 2m+1 sampled tilts; the coarse
  // scan (every other tilt) misses more, and the miss is first order in the spacing
  const Vec3 lo = vr.min - Vec3::Constant(0.05), hi = vr.max + Vec3::Constant(0.05);
  std::mt19937_64 rng(2026);
  std::uniform_real_distribution<double> u(0, 1);
  const int m = 128;
  long fine = 0, coarse = 0;
  for (int k = 0; k < samples; ++k) {
    const Vec3 p(lo.x() + (hi.x() - lo.x()) * u(rng), lo.y() + (hi.y() - lo.y()) * u(rng),
                 lo.z() + (hi.z() - lo.z()) * u(rng));
    bool c = false, f = false;
    for (int j = 0; j <= 2 * m && !c; ++j)
      if (check_limits(r, Pose{p, r.phi_range.min + (r.phi_range.max - r.phi_range.min) * j / (2 * m)}).empty()) {
        f = true;
        c = j % 2 == 0;
      }
    fine += f;
    coarse += c;
  }
  const double box = (hi - lo).prod();
  const double pf = static_cast<double>(fine) / samples;
  const double sigma = box * std::sqrt(pf * (1 - pf) / samples);
  const double extrapolated = box * (2.0 * fine - coarse) / samples;
  std::printf("Monte Carlo, %d points, tilts sampled at %d and %d: %.5f and %.5f m^3, extrapolated %.5f +- %.5f m^3\n",
              samples, m + 1, 2 * m + 1, box * coarse / samples, box * pf, extrapolated, sigma);
  std::printf("difference from volume(): %.3f %% (one sigma %.3f %%)\n", 100 * (extrapolated - vr.volume) / vr.volume,
              100 * sigma / vr.volume);
  return 0;
}
