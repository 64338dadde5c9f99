#include "svnav/sim/stereo_source.hpp"

#include <cmath>

#include "util.hpp"

namespace svnav::sim {

SimStereoSource::SimStereoSource(Simulator& sim, const SimStereoSourceParams& params)
    : sim_(sim), params_(params) {
  params_.validate();
}

bool SimStereoSource::read(StereoFrame& frame) {
  if (params_.max_frames >= 0 && frames_ >= params_.max_frames) return false;
  if (params_.advance_time) {
    const double t = static_cast<double>(frames_) * 1e9 / params_.frame_rate_hz;
    sim_.advance_to(static_cast<int64_t>(std::llround(t)));
  }
  RenderRequest request;
  request.grey = !params_.colour;
  sim_.render(render_, request);
  if (params_.colour) {
    render_.left_bgr.copyTo(frame.left);
    render_.right_bgr.copyTo(frame.right);
  } else {
    render_.left_grey.copyTo(frame.left);
    render_.right_grey.copyTo(frame.right);
  }
  frame.stamp_ns = render_.stamp_ns;
  frame.sequence = frames_++;
  return true;
}

cv::Size SimStereoSource::image_size() const {
  const SimCameraParams& c = sim_.params().camera;
  return {c.width_px, c.height_px};
}

std::string SimStereoSource::description() const {
  const SimCameraParams& c = sim_.params().camera;
  return "simulated stereo camera in world '" + sim_.world().name + "' (" +
         std::to_string(c.width_px) + "x" + std::to_string(c.height_px) + ", " +
         detail::fmt(params_.frame_rate_hz) + " Hz, seed " + std::to_string(sim_.params().seed) +
         ")";
}

}  // namespace svnav::sim
