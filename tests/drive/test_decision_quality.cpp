// Decision quality on `real`-rendered frames (sim::real_camera: gain, vignetting, defocus, shot
// and read noise, MJPG, distortion and misalignment of two cheap webcams) against the
// simulator's ground truth; the scoring rules are in decision_quality.hpp. The worlds include a
// room painted plain everywhere and a room of tables and chairs on 1.2-2 cm legs
// (tests/drive/worlds).
//
// Tuning and evaluation use different seeds (the seed draws the poses, the webcam pair and the
// sensor noise): svnav-drive's perception defaults were chosen with tune_perception on seed 11
// (docs/navigation.md, "Perception that copes"); this test asserts the targets on seed 23, which
// was not used for tuning.
// SVNAV_DQ_VERBOSE=1 prints every frame whose decision differs or whose obstacle is missed.
#include <catch2/catch.hpp>

#include <string>

#include "decision_quality.hpp"

using namespace svnav;

namespace {

constexpr uint64_t kEvaluationSeed = 23;  // tuning used seed 11 (tune_perception's default)

}  // namespace

TEST_CASE("decision quality: recall, false turns and agreement with the true decision", "[slow]") {
  test::DqScore all;
  test::DqSetup setup;
  setup.want = 60;
  setup.seed = kEvaluationSeed;
  for (const std::string& world :
       {std::string("office"), std::string("corridor"), std::string("person"), std::string("ledge"),
        std::string(SVNAV_DRIVE_WORLDS "/plain_room.yaml"),
        std::string(SVNAV_DRIVE_WORLDS "/thin_legs.yaml")}) {
    setup.world = world;
    const test::DqScore s = test::score_world(setup);
    test::print_score(world.substr(world.find_last_of('/') + 1).c_str(), s);
    CHECK(s.positives >= setup.want / 2);
    CHECK(s.negatives >= setup.want / 2);
    all.add(s);
  }
  test::print_score("all", all);
  // Targets: recall >= 99 % (textured positives, overlap required), false STOP/turn <= 1 %,
  // agreement >= 95 %; plain positives detected or handed to the sonars >= 99 %.
  CHECK(all.thin_positives >= 20);
  CHECK(all.recall() >= 0.99);
  CHECK(all.thin_recall() >= 0.99);
  CHECK(all.plain_coverage() >= 0.99);
  CHECK(all.false_rate() <= 0.01);
  CHECK(all.agreement() >= 0.95);
}
