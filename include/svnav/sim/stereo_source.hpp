// A StereoSource backed by the simulator: each read() advances simulated time to the next frame
// and renders the pair there, keeping the frame's ground truth.
#pragma once

#include <cstdint>
#include <string>

#include "svnav/camera.hpp"
#include "svnav/sim/renderer.hpp"
#include "svnav/sim/simulator.hpp"

namespace svnav::sim {

struct SimStereoSourceParams {
  double frame_rate_hz = 10.0;  ///< frames per simulated second, 0.1..120
  bool colour = true;           ///< deliver BGR (CV_8UC3) images; false: grey (CV_8UC1)
  bool advance_time = true;     ///< read() steps the simulator to the next frame time; false:
                                ///< render at the current time (someone else steps it)
  int64_t max_frames = -1;      ///< read() returns false after this many frames; -1 = endless

  void validate() const;
};

/// Simulated stereo camera. Frame k is stamped k / frame_rate_hz (simulated time). The
/// simulator must outlive the source.
class SimStereoSource : public StereoSource {
 public:
  /// Throws Error when the parameters are invalid.
  explicit SimStereoSource(Simulator& sim, const SimStereoSourceParams& params = {});

  bool read(StereoFrame& frame) override;
  cv::Size image_size() const override;
  std::string description() const override;

  /// Everything rendered for the last frame (ground truth included).
  const StereoRender& last_render() const { return render_; }
  /// Frames delivered so far.
  int64_t frames() const { return frames_; }

 private:
  Simulator& sim_;
  SimStereoSourceParams params_;
  StereoRender render_;
  int64_t frames_ = 0;
};

}  // namespace svnav::sim
