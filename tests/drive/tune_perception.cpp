// Tuning tool (not a test): scores Perception's decision quality on rendered frames of a set of
// worlds for one set of parameters, so defaults can be chosen on tuning seeds before the test
// asserts them on other seeds. Usage:
//   tune_perception [key=value ...]
//   keys: worlds=office,corridor,...  seed=11  want=60  texture=N  uniqueness=N  lr=N
//         window=N  min_area=N  dilation=N  thin_height=N  thin_area=N  min_fraction=F
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "decision_quality.hpp"

using namespace svnav;

int main(int argc, char** argv) {
  test::DqSetup setup;
  std::vector<std::string> worlds = {"office",
                                     "corridor",
                                     "person",
                                     "ledge",
                                     SVNAV_DRIVE_WORLDS "/plain_room.yaml",
                                     SVNAV_DRIVE_WORLDS "/thin_legs.yaml"};
  setup.want = 60;
  setup.seed = 11;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto eq = a.find('=');
    if (eq == std::string::npos) {
      std::fprintf(stderr, "tune_perception: expected key=value, got '%s'\n", a.c_str());
      return 2;
    }
    const std::string k = a.substr(0, eq), v = a.substr(eq + 1);
    MatcherParams& m = setup.perception.matcher;
    SegmenterParams& sg = setup.perception.segmenter;
    if (k == "worlds") {
      worlds.clear();
      std::stringstream ss(v);
      std::string w;
      while (std::getline(ss, w, ',')) {
        worlds.push_back(w.find(".yaml") == std::string::npos && w.rfind("dev:", 0) == 0
                             ? std::string(SVNAV_DRIVE_WORLDS) + "/" + w.substr(4) + ".yaml"
                             : w);
      }
    } else if (k == "seed") {
      setup.seed = std::stoull(v);
    } else if (k == "want") {
      setup.want = std::stoi(v);
    } else if (k == "texture") {
      m.texture_threshold = std::stoi(v);
    } else if (k == "uniqueness") {
      m.uniqueness_ratio = std::stoi(v);
    } else if (k == "lr") {
      m.lr_max_diff = std::stoi(v);
    } else if (k == "window") {
      m.window = std::stoi(v);
    } else if (k == "speckle") {
      m.speckle_window = std::stoi(v);
    } else if (k == "min_area") {
      sg.min_area_px = std::stoi(v);
    } else if (k == "dilation") {
      sg.dilation_size_px = std::stoi(v);
    } else if (k == "min_fraction") {
      setup.perception.navigation.min_confident_fraction = std::stod(v);
    } else if (k == "verbose") {
      setup.verbose = v == "1";
    } else {
      std::fprintf(stderr, "tune_perception: unknown key '%s'\n", k.c_str());
      return 2;
    }
  }
  try {
    test::DqScore all;
    for (const std::string& w : worlds) {
      setup.world = w;
      const test::DqScore s = test::score_world(setup);
      const std::string name = w.substr(w.find_last_of('/') + 1);
      test::print_score(name.c_str(), s);
      all.add(s);
    }
    test::print_score("all", all);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tune_perception: %s\n", e.what());
    return 1;
  }
  return 0;
}
