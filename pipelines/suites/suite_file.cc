#include "pipelines/suites/suite_file.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <set>
#include <system_error>

#include "core/error.h"
#include "core/json_field.h"
#include "core/pose.h"
#include "core/util.h"
#include "pipelines/recognize/methods.h"
#include "sim/scene/scene_file.h"

namespace posebench::pipelines::internal {

namespace fs = std::filesystem;
using json = nlohmann::json;

const ThresholdSpec* FindThreshold(const std::string& key) {
  for (const ThresholdSpec& spec : kThresholds)
    if (key == spec.key) return &spec;
  return nullptr;
}

namespace {

std::uint64_t Seed(const JsonField& field) {
  if (!field.value().is_number_integer() ||
      (field.value().is_number_integer() && !field.value().is_number_unsigned() &&
       field.value().get<std::int64_t>() < 0))
    field.Fail("expected an integer >= 0");
  return field.value().get<std::uint64_t>();
}

int PositiveInt(const JsonField& field, int max) {
  const int value = field.Int();
  if (value < 1 || value > max)
    field.Fail("must be in 1.." + std::to_string(max) + ", got " + std::to_string(value));
  return value;
}

double PositiveNumber(const JsonField& field) {
  const double value = field.Number();
  if (value <= 0) field.Fail("must be positive, got " + std::to_string(value));
  return value;
}

// A length in meters: positive and at most kMaxPlausibleDistanceM (core/pose.h).
double PositiveLength(const JsonField& field) {
  const double value = PositiveNumber(field);
  if (value > kMaxPlausibleDistanceM)
    field.Fail("must be at most " + FormatNumber(kMaxPlausibleDistanceM) + " m, got " +
               FormatNumber(value));
  return value;
}

bool LooksLikePath(const std::string& name) {
  return name.find('/') != std::string::npos || name.find('\\') != std::string::npos ||
         fs::path(name).has_extension();
}

fs::path Canonical(const fs::path& path) {
  std::error_code ec;
  fs::path canonical = fs::weakly_canonical(fs::absolute(path), ec);
  return ec ? fs::absolute(path).lexically_normal() : canonical;
}

// The scene file's objects, reordered into the suite's order (scenes/SUITES.md, "Object ids"),
// with absolute paths so that the derived file reads the same from the work folder.
json DeriveSceneFile(Suite& suite, const JsonField& objects_field_or_test, bool objects_given,
                     std::ostream& notes) {
  const fs::path& scene_path = suite.test->scene_file;
  const sim::SceneConfig config = sim::LoadSceneConfig(scene_path);  // names the scene file
  json scene = ParseJsonFile(scene_path);
  const fs::path scene_dir = scene_path.parent_path();

  std::vector<fs::path> scene_meshes;
  for (const sim::SceneObjectConfig& object : config.objects)
    scene_meshes.push_back(Canonical(object.mesh_path));
  if (!objects_given) {
    for (const sim::SceneObjectConfig& object : config.objects) {
      suite.mesh_paths.push_back(Canonical(object.mesh_path));
      suite.object_names.push_back(object.name);
    }
  }

  json objects = json::array();
  std::set<std::size_t> used;
  for (std::size_t k = 0; k < suite.mesh_paths.size(); ++k) {
    std::size_t j = 0;
    while (j < scene_meshes.size() && scene_meshes[j] != suite.mesh_paths[k]) ++j;
    if (j == scene_meshes.size()) {
      objects_field_or_test.At(k).Fail("not in the test scene file " + scene_path.string() +
                                       ": the test scenes must contain every object of the suite");
    }
    used.insert(j);
    json entry = scene["objects"][j];
    entry["mesh"] = suite.mesh_paths[k].string();
    if (!entry.contains("name")) entry["name"] = config.objects[j].name;
    if (std::abs(config.objects[j].scale - suite.mesh_scale) > 1e-12) {
      throw InputError(suite.file, "mesh_scale: " + std::to_string(suite.mesh_scale) +
                                       " differs from the scale " +
                                       std::to_string(config.objects[j].scale) + " of " +
                                       scene_path.string() + " objects[" + std::to_string(j) +
                                       "]; the turntable and the scenes must agree");
    }
    entry["scale"] = suite.mesh_scale;
    objects.push_back(entry);
  }
  for (std::size_t j = 0; j < config.objects.size(); ++j) {
    if (!used.count(j))
      notes << "note: " << scene_path.string() << " objects[" << j << "] ("
            << config.objects[j].name
            << ") is not a suite object and is left out of the test scenes\n";
  }
  scene["objects"] = objects;
  // A table texture image is relative to the scene file; the derived file lives elsewhere.
  if (scene.contains("support") && scene["support"].contains("table") &&
      scene["support"]["table"].contains("texture")) {
    const std::string texture = scene["support"]["table"]["texture"].get<std::string>();
    if (texture != "wood" && texture != "checker" && texture != "plain")
      scene["support"]["table"]["texture"] = Canonical(scene_dir / texture).string();
  }
  return scene;
}

// The training keys of a "recognizer" section or a "recognizers" entry.
RecognizerSection ParseTraining(const JsonField& r) {
  RecognizerSection recognizer;
  if (r.Has("command")) {
    recognizer.command = r.Get("command").String();
    if (recognizer.command.find_first_not_of(" \t") == std::string::npos)
      r.Get("command").Fail("must be a command line");
    for (const char* key : {"method", "word_ratio", "sift_contrast", "min_votes",
                            "calibration_every", "calibrate_scenes", "calibrate_precision",
                            "shape_keypoints", "tang_geometry", "liu_radius_fraction"})
      if (r.Has(key))
        r.Get(key).Fail(
            "is a setting of posebench's own methods; an external \"command\" "
            "trains nothing");
  }
  recognizer.method = r.StringOr("method", recognizer.method);
  if (!IsMethodName(recognizer.method))
    r.Get("method").Fail("must be mopg, mog6d, ppf, tang or liu");
  recognizer.word_ratio = r.NumberOr("word_ratio", recognizer.word_ratio);
  if (recognizer.word_ratio <= 0 || recognizer.word_ratio > 1)
    r.Get("word_ratio").Fail("must be in (0, 1]");
  if (r.Has("sift_contrast")) recognizer.sift_contrast = PositiveNumber(r.Get("sift_contrast"));
  if (r.Has("min_votes")) recognizer.min_votes = PositiveNumber(r.Get("min_votes"));
  if (r.Has("calibration_every"))
    recognizer.calibration_every = PositiveInt(r.Get("calibration_every"), 1000);
  if (r.Has("calibrate_scenes")) {
    recognizer.calibrate_scenes = r.Get("calibrate_scenes").Int();
    if (recognizer.calibrate_scenes < 0 || recognizer.calibrate_scenes > 100)
      r.Get("calibrate_scenes").Fail("must be in 0..100 (0: no calibration)");
  }
  if (r.Has("calibrate_precision")) {
    recognizer.calibrate_precision = PositiveNumber(r.Get("calibrate_precision"));
    if (recognizer.calibrate_precision > 1) r.Get("calibrate_precision").Fail("must be in (0, 1]");
  }
  recognizer.shape_keypoints = r.BoolOr("shape_keypoints", false);
  if (r.Has("tang_geometry")) {
    const JsonField geometry = r.Get("tang_geometry");
    recognizer.tang_geometry = geometry.String();
    if (recognizer.method != "tang")
      geometry.Fail("is a setting of tang, not " + recognizer.method);
    if (recognizer.tang_geometry != "reconstructed" && recognizer.tang_geometry != "exact")
      geometry.Fail("must be reconstructed or exact, got '" + recognizer.tang_geometry + "'");
  }
  if (r.Has("liu_radius_fraction")) {
    const JsonField fraction = r.Get("liu_radius_fraction");
    recognizer.liu_radius_fraction = fraction.Number();
    if (recognizer.method != "liu") fraction.Fail("is a setting of liu, not " + recognizer.method);
    if (!(recognizer.liu_radius_fraction > 0 && recognizer.liu_radius_fraction <= 4))
      fraction.Fail("must be in (0, 4]");
  }
  if (recognizer.shape_keypoints && recognizer.method != "mopg" && recognizer.method != "mog6d")
    r.Get("shape_keypoints")
        .Fail("is a setting of the MoG methods (mopg, mog6d), not " + recognizer.method);
  return recognizer;
}

// The keys of "test" (or of a "recognizers" entry) that say how the recognizer runs; those
// absent keep their value in `settings`.
void ParseRecognizeSettings(const JsonField& f, RecognizeSettings& settings) {
  if (f.Has("min_score")) settings.min_score = PositiveNumber(f.Get("min_score"));
  settings.verify = f.BoolOr("verify", settings.verify);
  if (f.Has("min_fit")) {
    settings.min_fit = PositiveNumber(f.Get("min_fit"));
    if (settings.min_fit > 1) f.Get("min_fit").Fail("must be in (0, 1]");
  }
  if (f.Has("recognize_every")) {
    settings.recognize_every = f.Get("recognize_every").Int();
    if (settings.recognize_every < 0)
      f.Get("recognize_every").Fail("must be 0 (once per scene) or a positive number of frames");
  }
  settings.single_frame = f.BoolOr("single_frame", settings.single_frame);
  settings.learn = f.BoolOr("learn", settings.learn);
}

// A "thresholds" object (the suite's, or a recognizer's own when `recognizer` is given), in
// kThresholds' order.
std::vector<Threshold> ParseThresholds(const JsonField& thresholds, const Suite& suite,
                                       const RecognizerSection* recognizer = nullptr) {
  if (!thresholds.value().is_object()) thresholds.Fail("expected an object");
  if (thresholds.value().empty()) thresholds.Fail("must set at least one threshold");
  std::vector<Threshold> out;
  for (const auto& [key, value] : thresholds.value().items()) {
    const JsonField field = thresholds.Get(key);
    const ThresholdSpec* spec = FindThreshold(key);
    (void)value;
    if (!spec) {
      std::string known;
      for (const ThresholdSpec& s : kThresholds)
        known += (known.empty() ? "" : ", ") + std::string(s.key);
      field.Fail("unknown threshold (known: " + known + ")");
    }
    const double limit = field.Number();
    if (spec->from_compare && !suite.compare) field.Fail("needs a \"compare\" section");
    if (spec->from_compare && recognizer && !recognizer->Mog())
      field.Fail("compare-models runs the MoG methods (mopg, mog6d), not this recognizer");
    if (!spec->from_compare && !suite.test) field.Fail("needs a \"test\" section");
    if (key == "min_ar_vsd" && suite.test && !suite.test->vsd)
      field.Fail("needs VSD (test.vsd is false)");
    out.push_back({key, limit});
  }
  // The table lists figures in kThresholds' order (evaluation first, then compare-models), not
  // in the JSON reader's alphabetical order.
  std::sort(out.begin(), out.end(), [](const Threshold& a, const Threshold& b) {
    return FindThreshold(a.key) < FindThreshold(b.key);
  });
  return out;
}

// What a recognizer's method allows. `settings` is where its test settings come from (the test
// section, or its entry).
void CheckRecognizer(const RecognizerSection& recognizer, const Suite& suite,
                     const JsonField& settings, const JsonField& root) {
  if (suite.compare && !suite.side_by_side && !recognizer.Mog())
    root.Get("compare").Fail(
        recognizer.Trained() ? "compare-models runs the MoG methods (mopg, mog6d), not ppf or tang"
                             : "compare-models runs posebench's MoG methods, not a \"command\"");
  if (!suite.test) return;
  const RecognizeSettings& s = recognizer.recognize;
  // Each frame of a sweep is an arrangement of its own: fusing its views would mix them.
  if (suite.test->occlusion_per_bin > 0 && recognizer.Trained() && !s.single_frame)
    settings.Fail(
        "an occlusion sweep's frames are each an arrangement of its own: recognize them one by "
        "one (\"single_frame\": true)");
  if (!recognizer.Trained() && (s.single_frame || s.recognize_every != 0))
    settings.Fail(
        "single_frame and recognize_every are settings of posebench's own methods; an external "
        "\"command\" sees the whole split");
  if (!s.learn) return;
  const JsonField learn =
      settings.Has("learn") ? settings.Get("learn") : root.Get("test").Get("learn");
  if (!s.verify) learn.Fail("learns from verified detections only; it needs \"verify\": true");
  if (!recognizer.Mog())
    learn.Fail("only posebench's MoG methods (mopg, mog6d) learn, not ppf, tang or a \"command\"");
}
}  // namespace

Suite LoadSuite(const fs::path& path, std::ostream& notes) {
  Suite suite;
  suite.file = path;
  suite.raw = ParseJsonFile(path);
  const JsonField root(suite.raw, path, "");
  root.CheckKeys({"description", "objects", "mesh_scale", "turntable", "recognizer", "recognizers",
                  "test", "compare", "thresholds", "debug_offset_m", "debug_oracle"});
  if (root.Has("description")) root.Get("description").String();
  const fs::path suite_dir = fs::absolute(path).parent_path();

  if (root.Has("mesh_scale")) suite.mesh_scale = PositiveNumber(root.Get("mesh_scale"));
  const bool objects_given = root.Has("objects");
  if (objects_given) {
    const JsonField objects = root.Get("objects");
    if (objects.ArraySize() == 0) objects.Fail("must name at least one object");
    for (std::size_t k = 0; k < objects.ArraySize(); ++k) {
      const JsonField item = objects.At(k);
      const std::string name = item.String();
      const fs::path mesh =
          LooksLikePath(name) ? suite_dir / name : sim::DefaultObjectsDir() / (name + ".glb");
      std::error_code ec;
      if (!fs::is_regular_file(mesh, ec)) {
        item.Fail(LooksLikePath(name)
                      ? "no such mesh file " + mesh.string()
                      : "no default object '" + name + "' (no " + mesh.string() + ")");
      }
      const fs::path canonical = Canonical(mesh);
      for (const fs::path& other : suite.mesh_paths)
        if (other == canonical) item.Fail("the same mesh is named twice");
      suite.mesh_paths.push_back(canonical);
      suite.object_names.push_back(fs::path(name).stem().string());
    }
  }

  if (root.Has("turntable")) {
    const JsonField t = root.Get("turntable");
    t.CheckKeys({"elevations_deg", "placements", "sphere_orientations", "frames_per_rev",
                 "distance_m", "seed", "sensor", "background", "environment", "random_lights"});
    if (t.Has("placements")) {
      const JsonField p = t.Get("placements");
      if (p.ArraySize() == 0) p.Fail("must list at least one placement");
      suite.turntable.placements.clear();
      for (std::size_t i = 0; i < p.ArraySize(); ++i) {
        const std::string value = p.At(i).String();
        if (value != "upright" && value != "side" && value != "resting" && value != "sphere")
          p.At(i).Fail("must be upright, side, resting or sphere");
        if (std::find(suite.turntable.placements.begin(), suite.turntable.placements.end(),
                      value) != suite.turntable.placements.end())
          p.At(i).Fail("is listed twice");
        suite.turntable.placements.push_back(value);
      }
    }
    if (t.Has("sphere_orientations"))
      suite.turntable.sphere_orientations = PositiveInt(t.Get("sphere_orientations"), 64);
    if (t.Has("elevations_deg")) {
      const JsonField e = t.Get("elevations_deg");
      if (e.ArraySize() == 0) e.Fail("must list at least one elevation");
      suite.turntable.elevations_deg.clear();
      for (std::size_t i = 0; i < e.ArraySize(); ++i) {
        const double value = e.At(i).Number();
        if (value <= 0 || value >= 90) e.At(i).Fail("must be in (0, 90) degrees");
        suite.turntable.elevations_deg.push_back(value);
      }
    }
    if (t.Has("frames_per_rev"))
      suite.turntable.frames_per_rev = PositiveInt(t.Get("frames_per_rev"), 3600);
    if (t.Has("distance_m")) suite.turntable.distance_m = PositiveLength(t.Get("distance_m"));
    if (t.Has("seed")) suite.turntable.seed = Seed(t.Get("seed"));
    suite.turntable.sensor = t.StringOr("sensor", suite.turntable.sensor);
    suite.turntable.random_lights = t.BoolOr("random_lights", suite.turntable.random_lights);
    suite.turntable.background = t.StringOr("background", suite.turntable.background);
    if (suite.turntable.background != "none" && suite.turntable.background != "wall" &&
        suite.turntable.background != "clutter")
      t.Get("background").Fail("must be none, wall or clutter");
    if (t.Has("environment"))
      suite.turntable.environment = sim::ParseEnvironmentField(t.Get("environment")).Describe();
  }

  if (root.Has("recognizer") && root.Has("recognizers"))
    root.Get("recognizers")
        .Fail("either one \"recognizer\" or a list of \"recognizers\", not both");

  if (root.Has("test")) {
    const JsonField t = root.Get("test");
    t.CheckKeys({"scene_file", "scenes", "seed", "recognize_every", "single_frame", "min_score",
                 "verify", "min_fit", "learn", "vsd", "overlays", "occlusion"});
    TestSection test;
    const JsonField scene_file = t.Get("scene_file");
    test.scene_file = Canonical(suite_dir / scene_file.String());
    std::error_code ec;
    if (!fs::is_regular_file(test.scene_file, ec))
      scene_file.Fail("no such scene file " + test.scene_file.string());
    if (t.Has("scenes")) test.scenes = PositiveInt(t.Get("scenes"), 100000);
    if (t.Has("seed")) test.seed = Seed(t.Get("seed"));
    ParseRecognizeSettings(t, test.recognize);
    test.vsd = t.BoolOr("vsd", true);
    if (t.Has("overlays")) {
      test.overlays = t.Get("overlays").Int();
      if (test.overlays < 0) t.Get("overlays").Fail("must be >= 0");
    }
    if (t.Has("occlusion")) {
      const JsonField o = t.Get("occlusion");
      o.CheckKeys({"per_bin", "max_candidates"});
      test.occlusion_per_bin = PositiveInt(o.Get("per_bin"), 1000);
      if (o.Has("max_candidates"))
        test.occlusion_max_candidates = PositiveInt(o.Get("max_candidates"), 1000000);
      if (t.Has("scenes"))
        t.Get("scenes").Fail("an occlusion sweep renders frames, not arrangements: leave it out");
    }
    suite.test = test;
  }
  if (!objects_given && !suite.test)
    root.Fail("missing key 'objects' (it may only be left out when \"test\" names a scene file)");

  if (root.Has("compare")) {
    const JsonField c = root.Get("compare");
    c.CheckKeys({"every", "seed", "turntable_seed", "start_angle_deg", "max_translation_m"});
    CompareSection compare;
    if (c.Has("every")) compare.every = PositiveInt(c.Get("every"), 100000);
    if (c.Has("seed")) compare.seed = Seed(c.Get("seed"));
    // By default the second sequences differ in noise and see the views halfway between the
    // first ones, as the seed 000 protocol asks (no evaluation view is a training view).
    compare.turntable_seed =
        c.Has("turntable_seed") ? Seed(c.Get("turntable_seed")) : suite.turntable.seed + 1;
    compare.start_angle_deg = c.NumberOr("start_angle_deg", 180.0 / suite.turntable.frames_per_rev);
    if (c.Has("max_translation_m"))
      compare.max_translation_m = PositiveLength(c.Get("max_translation_m"));
    suite.compare = compare;
  }
  if (!suite.test && !suite.compare)
    root.Fail("needs a \"test\" section, a \"compare\" section or both (nothing to gate on)");

  // The suite's thresholds: required unless every entry of "recognizers" has its own.
  std::vector<Threshold> suite_thresholds;
  bool every_entry_has_thresholds = root.Has("recognizers");
  if (root.Has("recognizers")) {
    const JsonField list = root.Get("recognizers");
    for (std::size_t k = 0; k < list.ArraySize(); ++k)
      every_entry_has_thresholds = every_entry_has_thresholds && list.At(k).Has("thresholds");
  }
  if (root.Has("thresholds") || !every_entry_has_thresholds)
    suite_thresholds = ParseThresholds(root.Get("thresholds"), suite);

  const RecognizeSettings test_settings = suite.test ? suite.test->recognize : RecognizeSettings{};
  if (root.Has("recognizers")) {
    suite.side_by_side = true;
    const JsonField list = root.Get("recognizers");
    if (list.ArraySize() == 0) list.Fail("must list at least one recognizer");
    std::set<std::string> names;
    for (std::size_t k = 0; k < list.ArraySize(); ++k) {
      const JsonField entry = list.At(k);
      entry.CheckKeys({"name", "method", "command", "word_ratio", "sift_contrast", "min_votes",
                       "calibration_every", "calibrate_scenes", "calibrate_precision",
                       "shape_keypoints", "tang_geometry", "liu_radius_fraction", "recognize_every",
                       "single_frame", "min_score", "verify", "min_fit", "learn", "thresholds"});
      RecognizerSection recognizer = ParseTraining(entry);
      if (entry.Has("name")) {
        recognizer.name = entry.Get("name").String();
      } else if (!recognizer.command.empty()) {
        entry.Fail("missing key 'name' (an external \"command\" needs a name for its folders)");
      } else {
        recognizer.name = recognizer.method;
      }
      if (recognizer.name.empty() || recognizer.name.size() > 40 ||
          recognizer.name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_-") !=
              std::string::npos)
        (entry.Has("name") ? entry.Get("name") : entry)
            .Fail("a name must be 1-40 of a-z, 0-9, _ and - (it names folders), got '" +
                  recognizer.name + "'");
      if (!names.insert(recognizer.name).second)
        (entry.Has("name") ? entry.Get("name") : entry)
            .Fail("the name '" + recognizer.name +
                  "' is used twice (give each recognizer its own \"name\")");
      recognizer.recognize = test_settings;
      ParseRecognizeSettings(entry, recognizer.recognize);
      if (!suite.test)
        for (const char* key :
             {"recognize_every", "single_frame", "min_score", "verify", "min_fit", "learn"})
          if (entry.Has(key)) entry.Get(key).Fail("only applies with a \"test\" section");
      recognizer.thresholds = entry.Has("thresholds")
                                  ? ParseThresholds(entry.Get("thresholds"), suite, &recognizer)
                                  : suite_thresholds;
      CheckRecognizer(recognizer, suite, entry, root);
      suite.recognizers.push_back(recognizer);
    }
    if (suite.compare && std::none_of(suite.recognizers.begin(), suite.recognizers.end(),
                                      [](const RecognizerSection& r) { return r.Mog(); }))
      root.Get("compare").Fail(
          "compare-models runs the MoG methods (mopg, mog6d); no recognizer listed is one");
  } else {
    RecognizerSection recognizer;
    if (root.Has("recognizer")) {
      const JsonField r = root.Get("recognizer");
      r.CheckKeys({"method", "word_ratio", "sift_contrast", "min_votes", "calibration_every",
                   "calibrate_scenes", "calibrate_precision", "shape_keypoints", "tang_geometry",
                   "liu_radius_fraction", "command"});
      recognizer = ParseTraining(r);
    }
    recognizer.recognize = test_settings;
    recognizer.thresholds = suite_thresholds;
    CheckRecognizer(recognizer, suite, root.Has("test") ? root.Get("test") : root, root);
    suite.recognizers.push_back(recognizer);
  }

  if (root.Has("debug_offset_m")) {
    suite.debug_offset_m = root.Get("debug_offset_m").Number();
    if (std::abs(suite.debug_offset_m) > kMaxPlausibleDistanceM)
      root.Get("debug_offset_m")
          .Fail("must be within +-" + FormatNumber(kMaxPlausibleDistanceM) + " m, got " +
                FormatNumber(suite.debug_offset_m));
    if (!suite.test) root.Get("debug_offset_m").Fail("only applies with a \"test\" section");
  }

  if (root.Has("debug_oracle")) {
    suite.debug_oracle = root.Get("debug_oracle").Bool();
    if (!suite.test) root.Get("debug_oracle").Fail("only applies with a \"test\" section");
  }

  if (suite.test) {
    suite.derived_scene = DeriveSceneFile(
        suite, objects_given ? root.Get("objects") : root.Get("test"), objects_given, notes);
    if (suite.test->occlusion_per_bin > 0) {
      // The sweep draws from the scene file's seed; test.seed, when given, replaces it.
      if (suite.test->seed) suite.derived_scene["seed"] = *suite.test->seed;
      const std::string target = suite.derived_scene.value("target", std::string());
      if (target.empty())
        root.Get("test")
            .Get("occlusion")
            .Fail("the scene file " + suite.test->scene_file.string() +
                  " names no \"target\" (the object the sweep hides)");
      const json& objects = suite.derived_scene["objects"];
      if (std::none_of(objects.begin(), objects.end(),
                       [&](const json& o) { return o.value("name", "") == target; }))
        root.Get("test")
            .Get("occlusion")
            .Fail("the scene file's target '" + target + "' is not a suite object");
    }
  }
  return suite;
}

}  // namespace posebench::pipelines::internal
