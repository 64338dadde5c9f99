// Decision quality on frames rendered under the `real` profile (the simulator renders with
// sim::real_camera drawn from the seed: gain, vignetting, defocus, shot and read noise, MJPG,
// distortion and misalignment of two cheap webcams; and real materials) against the
// simulator's ground truth; the scoring rules are in decision_quality.hpp. The worlds include a
// room painted plain everywhere and a room of tables and chairs on 1.2-2 cm legs
// (tests/drive/worlds).
//
// Tuning and evaluation use different seeds (the seed draws the poses, the webcam pair and the
// sensor noise): svnav-drive's perception defaults were chosen with tune_perception on seeds 11
// and 12 (docs/navigation.md, "Perception that copes"); this test asserts on seed 23, which was
// not used for tuning.
// Two sets of figures: the WHOLE decision (the drive's NavigationPolicy on vision and the
// simulator's `real` sonar and cliff readings, against the same policy on the true blobs and
// ideal readings) and VISION ALONE (the paper's vision rule on the blobs); both are defined in
// decision_quality.hpp.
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
  // WHOLE decision. Measured on this seed with svnav-drive's defaults: recall (STOP/turn over
  // the frames whose true whole decision is not FORWARD) 292/366 = 79.8 %, of the frames with a
  // true blob 289/360 = 80.3 %; safe (STOP/turn, or FORWARD at reduced speed on the sonars)
  // 353/366 = 96.4 %; false STOP/turn 6/321 = 1.9 % (0 of them STOP); agreement with the true
  // whole decision 553/721 = 76.7 %. Targets (99 %, <= 1 %, 95 %) NOT met. Floors a little
  // below the measured values:
  CHECK(all.w_negatives >= 300);
  CHECK(all.w_positives >= all.w_blob_positives);
  CHECK(all.whole_recall() >= 0.77);
  CHECK(all.whole_blob_recall() >= 0.78);
  CHECK(all.whole_safe_rate() >= 0.95);
  CHECK(all.whole_false_rate() <= 0.025);
  CHECK(all.whole_agreement() >= 0.74);
  // Too-near frames (nearer than the band, beyond the matcher's range; the sonars must see
  // them), whole decision only: measured STOP/turn 95/101 = 94.1 % of those whose true whole
  // decision is not FORWARD (95/105 of all); with deaf sonars 43/101.
  CHECK(all.near_positives >= 80);
  CHECK(all.near_positives_avoided >= 0.91 * all.near_positives);
  // The sonars carry the fusion: with every real sonar reading replaced by "no echo" the whole
  // recall falls to vision's (measured 165/366 = 45.1 %, true-blob frames 45.6 %, agreement
  // 61.4 %) and the recall, agreement and this check fail; with them 80.3 %.
  CHECK(all.whole_blob_recall() >= all.recall() + 0.25);
  // VISION ALONE. The targets are judged on the strict figures (decision_quality.hpp): recall
  // >= 99 % of all positives, false STOP/turn <= 1 % of the obstacle-free frames, agreement
  // >= 95 % of all scored frames. NOT met under the real profile. Measured on this seed with
  // svnav-drive's defaults (presmoothing sigma 2 px, 3 coverage strips per half): recall
  // 164/360 = 45.6 %, false 7/360 = 1.9 %, agreement 495/721 = 68.7 %, safe (detected, or handed
  // to the sonars in an unknown half) 345/360 = 95.8 %; before those two rules 30.3 %, 1.1 %,
  // 62.3 %, 96.7 % (docs/navigation.md). Floors a little below the measured values, so a
  // regression fails:
  CHECK(all.recall() >= 0.43);
  CHECK(all.safe_rate() >= 0.94);
  CHECK(all.false_rate() <= 0.025);
  CHECK(all.agreement() >= 0.66);
  // Thin legs (radius <= 3 cm; measured 34/34) and plain obstacles found or handed to the
  // sonars (measured 210/216):
  CHECK(all.thin_positives >= 20);
  CHECK(all.thin_recall() >= 0.99);
  CHECK(all.plain_coverage() >= 0.96);
  // The diagnostic figures (measured: textured recall 129/144 = 89.6 %, agreement without the
  // plain positives 466/505 = 92.3 %).
  CHECK(all.textured_recall() >= 0.86);
  CHECK(all.agreement_seen() >= 0.90);
}
