// posebench vocab, train, recognize and compare-models.

#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "core/error.h"
#include "pipelines/recognize/compare.h"
#include "pipelines/recognize/recognize.h"
#include "pipelines/recognize/train.h"
#include "pipelines/recognize/vocab.h"
#include "tools/flags.h"

namespace posebench::cli {

void AddVocabCommand(CLI::App& app, Run& run) {
  const auto vocab = std::make_shared<posebench::pipelines::VocabOptions>();
  auto* vocab_cmd = app.add_subcommand(
      "vocab", "build a visual vocabulary (k-means over SIFT descriptors) from image folders");
  vocab_cmd
      ->add_option("--images", vocab->image_dirs,
                   "folders of PNG/JPEG images (recursively; repeat or list several)")
      ->required();
  vocab_cmd->add_option("--words", vocab->words, "number of words (default 200)");
  vocab_cmd->add_option("--max-descriptors", vocab->max_descriptors,
                        "descriptors sampled for k-means (default 100000)");
  vocab_cmd->add_option("--seed", vocab->seed, "seed of the sampling and of k-means (default 0)");
  vocab_cmd->add_option("--out", vocab->out, "vocabulary file to write")->required();
  vocab_cmd->add_flag("--overwrite", vocab->overwrite, "replace an existing file");
  vocab_cmd->callback([&run, vocab] {
    run = [vocab] {
      posebench::pipelines::RunVocab(*vocab, &std::cout);
      return 0;
    };
  });
}

void AddTrainCommand(CLI::App& app, Run& run) {
  const auto train = std::make_shared<posebench::pipelines::TrainOptions>();
  auto* train_cmd = app.add_subcommand(
      "train", "train one MoG model per object from turntable sequences (BOP dataset)");
  train_cmd->add_option("--data", train->data_dir, "BOP dataset written by posebench turntable")
      ->required();
  train_cmd
      ->add_option("--out", train->out_dir,
                   "models folder to write (must be empty unless --overwrite)")
      ->required();
  auto* method = train_cmd->add_option(
      "--method", train->method,
      "mopg (seed 001, default), mog6d (seed 000), ppf (point pair features, "
      "from the dataset's meshes), tang (seed 002: SIFT on a reconstructed mesh, NBNN, PnP) or "
      "liu (seed 003: a learned sphere descriptor, 6-D voting, ICP)");
  train_cmd->add_option(
      "--tang-geometry", train->tang_geometry,
      "tang: reconstructed (default: the paper's Poisson mesh of the merged "
      "views and its silhouettes) or exact (the dataset's mesh and visible masks)");
  train_cmd->add_option("--liu-config", train->liu.config,
                        "liu: the encoder's widths, tiny, default or large (recognizer/README.md)");
  train_cmd->add_option("--liu-radius-fraction", train->liu.radius_fraction,
                        "liu: sphere radius as this fraction of the median shortest box edge of "
                        "the objects (default 1/3, the paper's)");
  train_cmd->add_option("--liu-views", train->liu.max_views,
                        "liu: training views per object in the database, spread evenly "
                        "(default 96)");
  train_cmd->add_option("--liu-inplane", train->liu.inplane_turns,
                        "liu: database copies of each sphere turned about the optical axis "
                        "(default 1)");
  train_cmd->add_option("--liu-keypoints", train->liu.keypoints_per_view,
                        "liu: FPS keypoints per training view (default 512, the paper's t_m)");
  train_cmd->add_option("--liu-points", train->liu.points_per_sphere,
                        "liu: points per sphere (default 256, the paper's n)");
  train_cmd->add_option("--liu-train-spheres", train->liu.train_spheres_per_object,
                        "liu: spheres per object the encoder trains on (default 4000)");
  train_cmd->add_option("--liu-epochs", train->liu.epochs,
                        "liu: encoder training epochs (default 10)");
  train_cmd->add_option("--seed", train->liu.seed,
                        "liu: seed of the encoder's weights and training order (default 0)");
  auto* vocabulary = train_cmd->add_option("--vocabulary", train->vocabulary,
                                           "vocabulary file (default: the shipped one)");
  train_cmd->add_option("--split", train->split, "split of the training sequences (default train)");
  train_cmd->add_flag("--use-noisy-poses", train->use_noisy_poses,
                      "camera poses from the perturbed trajectory in posebench.json");
  train_cmd->add_option(
      "--calibrate-scenes", train->fit_calibration.scenes,
      "clutter scenes of the training meshes rendered to calibrate the "
      "verification's fit threshold, fused and single frame (default 2 for "
      "mopg, mog6d and liu, 0 for ppf; 0 = none: recognize uses 0.5, liu the paper's 0.8)");
  train_cmd->add_option("--calibrate-precision", train->fit_calibration.target_precision,
                        "precision (ADD(-S) < 0.1 d) the calibrated threshold keeps in those "
                        "scenes (default 0.9)");
  const auto preset = std::make_shared<std::string>("default");
  auto* preset_option = train_cmd->add_option(
      "--preset", *preset,
      "default (every keypoint votes, components of a single vote dropped: the "
      "best measured) or paper (seed 000's rule: --word-ratio 0.8 --min-votes 1)");
  auto* word_ratio = train_cmd->add_option(
      "--word-ratio", train->word_ratio,
      "vote only when the nearest word is at most this times the second's distance (default 1: "
      "every keypoint votes; seed 000: 0.8, 20 % closer)");
  auto* sift_contrast = train_cmd->add_option("--sift-contrast", train->sift_contrast_threshold,
                                              "SIFT contrast threshold (default 0.04)");
  auto* min_votes = train_cmd->add_option(
      "--min-votes", train->min_votes,
      "drop model components of fewer votes (default 2; 1 keeps all, as seed 000)");
  auto* max_model_kib =
      train_cmd->add_option("--max-model-kib", train->max_model_kib,
                            "then drop the components of fewest votes until a model file fits "
                            "(default 1024; 0 = no limit)");
  train_cmd->add_option("--calibration-every", train->calibration_every,
                        "hold out one frame in N to calibrate the thresholds (default 9)");
  train_cmd->add_option("--calibration-views", train->calibration_views,
                        "held-out frames per calibration scene (default 4)");
  train_cmd->add_option("--objects", train->obj_ids, "obj_ids to train (default all)")
      ->delimiter(',');
  train_cmd->add_option("--threads", train->threads,
                        "threads, 0 = one per core; output is the same for any value");
  auto* global_features = train_cmd->add_flag(
      "--global-features", train->global_features,
      "seed 001's global features: each object segment's principal extents vote beside the "
      "keypoints (recognizer/README.md)");
  auto* shape_keypoints = train_cmd->add_flag(
      "--shape-keypoints", train->shape_keypoints,
      "keypoints from the depth's shape (ISS points, SHOT frames, shape-index words) vote beside "
      "the SIFT keypoints (recognizer/README.md, \"Shape keypoints\")");
  train_cmd->add_option("--add-to", train->add_to,
                        "a MoG models folder: train this dataset's objects with its vocabulary, "
                        "settings and threshold scale, and write its models and the new ones to "
                        "--out (new objects without retraining the others)");
  train_cmd->add_flag("--overwrite", train->overwrite, "replace the models in a non-empty folder");
  train_cmd->add_flag("--quiet", train->quiet, "no progress bar");
  train_cmd->callback([&run, train, preset, word_ratio, min_votes, method, vocabulary,
                       preset_option, sift_contrast, max_model_kib, global_features,
                       shape_keypoints] {
    const bool explicit_ratio = word_ratio->count() > 0, explicit_votes = min_votes->count() > 0;
    std::string folder_setting;  // a flag --add-to takes from the folder instead
    for (const CLI::Option* o : {method, vocabulary, preset_option, word_ratio, sift_contrast,
                                 min_votes, max_model_kib, global_features, shape_keypoints})
      if (o->count() > 0 && folder_setting.empty()) folder_setting = o->get_name();
    run = [train, preset, explicit_ratio, explicit_votes, folder_setting] {
      if (!train->add_to.empty() && !folder_setting.empty())
        throw posebench::InputError("--add-to: the method and settings are the folder's; drop " +
                                    folder_setting);
      if (*preset == "paper") {
        if (!explicit_ratio) train->word_ratio = 0.8;
        if (!explicit_votes) train->min_votes = 1;
      } else if (*preset != "default") {
        throw posebench::InputError("--preset: must be default or paper, got '" + *preset + "'");
      }
      posebench::pipelines::RunTrain(*train, &std::cout);
      return 0;
    };
  });
}

void AddRecognizeCommand(CLI::App& app, Run& run) {
  const auto recognize = std::make_shared<posebench::pipelines::RecognizeOptions>();
  auto* recognize_cmd = app.add_subcommand(
      "recognize",
      "detect and localize the trained objects in every scene of a BOP dataset (BOP results CSV)");
  recognize_cmd->add_option("--models", recognize->models_dir,
                            "models folder from posebench train (or --command)");
  recognize_cmd->add_option(
      "--command", recognize->command,
      "instead of --models: an external recognizer run under /bin/sh on the dataset, writing a "
      "BOP results CSV; {data} {split} {out} {threads} are replaced (also POSEBENCH_DATA, "
      "POSEBENCH_SPLIT, POSEBENCH_OUT, POSEBENCH_THREADS in its environment)");
  recognize_cmd->add_option("--data", recognize->data_dir, "BOP dataset")->required();
  recognize_cmd->add_option("--out", recognize->out_csv, "results CSV to write (BOP format)")
      ->required();
  recognize_cmd->add_option("--split", recognize->split, "split (default test)");
  recognize_cmd->add_option("--recognize-every", recognize->recognize_every,
                            "0: once per scene, after its last frame, detections reported in every "
                            "image (default); N: online, after every N frames");
  recognize_cmd->add_flag("--single-frame", recognize->single_frame,
                          "every frame its own scene (no camera poses needed)");
  recognize_cmd->add_option("--scenes", recognize->scene_ids, "scene ids (default all)")
      ->delimiter(',');
  recognize_cmd->add_option("--max-hypotheses", recognize->max_hypotheses,
                            "hypotheses kept per model after the correlation (default 10000)");
  recognize_cmd->add_option(
      "--min-score", recognize->min_score,
      "with --no-verify: report modes scoring at least this times the calibrated threshold "
      "(default 1)");
  const auto recognize_preset = std::make_shared<std::string>("default");
  recognize_cmd->add_option("--preset", *recognize_preset,
                            "default (verified detections) or paper (seed 000's rule: modes "
                            "thresholded by --min-score, as --no-verify)");
  recognize_cmd->add_flag("!--no-verify", recognize->verify,
                          "no verification against the depth: the seed papers' rule "
                          "(modes thresholded by --min-score)");
  recognize_cmd->add_option("--min-fit", recognize->min_fit,
                            "verified detections: the share of the predicted visible surface the "
                            "depth must confirm (default 0.5)");
  recognize_cmd->add_option("--verify-modes", recognize->verify_modes,
                            "modes of each object refined and verified (default 8)");
  recognize_cmd->add_option(
      "--verify-per-place", recognize->verify_per_place,
      "of them, at most this many within half the object's extent of each "
      "other, so a second instance gets slots (default 3, ppf 2; 0 = no limit)");
  recognize_cmd->add_option("--verify-starts", recognize->verify_starts,
                            "unclimbed start cells of the mode search prescreened per object "
                            "(default 1024)");
  recognize_cmd->add_option("--min-mode-score", recognize->min_mode_score,
                            "modes verified score at least this times the calibrated threshold "
                            "(default 0.1)");
  recognize_cmd
      ->add_option("--objects", recognize->obj_ids, "obj_ids of the models to use (default all)")
      ->delimiter(',');
  recognize_cmd->add_option("--ppf-frames", recognize->ppf_frames,
                            "ppf models: frames of a scene that vote, spread evenly (default 4; "
                            "every frame verifies)");
  recognize_cmd->add_option("--liu-keypoints", recognize->liu_keypoints,
                            "liu models: scene keypoints per voting frame (default 4096, the "
                            "paper's t_s)");
  recognize_cmd->add_option("--liu-sampling", recognize->liu_sampling,
                            "liu models: keypoints by fps (default) or random (the paper's RS)");
  recognize_cmd->add_option("--liu-frames", recognize->liu_frames,
                            "liu models: frames of a scene that vote, spread evenly (default 4; "
                            "every frame verifies)");
  recognize_cmd->add_flag("--learn", recognize->learn,
                          "MoG models: fold each scene's confirmed detections back into the "
                          "models, which the next scenes use (incremental learning)");
  recognize_cmd->add_option("--learn-min-fit", recognize->learn_min_fit,
                            "with --learn: the fit a detection needs to be learned from "
                            "(default 0.7)");
  recognize_cmd->add_option("--save-models", recognize->learned_models_dir,
                            "with --learn: write the models as learned to this new folder");
  recognize_cmd->add_option("--threads", recognize->threads, "threads, 0 = one per core");
  recognize_cmd->add_flag("--quiet", recognize->quiet, "no progress bar");
  recognize_cmd->callback([&run, recognize, recognize_preset] {
    run = [recognize, recognize_preset] {
      if (*recognize_preset == "paper")
        recognize->verify = false;
      else if (*recognize_preset != "default")
        throw posebench::InputError("--preset: must be default or paper, got '" +
                                    *recognize_preset + "'");
      posebench::pipelines::RunRecognize(*recognize, &std::cout);
      return 0;
    };
  });
}

void AddCompareModelsCommand(CLI::App& app, Run& run) {
  const auto compare = std::make_shared<posebench::pipelines::CompareModelsOptions>();
  auto* compare_cmd = app.add_subcommand("compare-models",
                                         "seed 000's instance recognition protocol: evaluation "
                                         "models of second sequences against every trained model");
  compare_cmd
      ->add_option("--models", compare->models_dir, "models folder trained on the first sequences")
      ->required();
  compare_cmd
      ->add_option("--data", compare->data_dir,
                   "turntable dataset of second sequences (another --seed and --start-angle)")
      ->required();
  compare_cmd->add_option("--split", compare->split, "split (default train)");
  compare_cmd->add_option("--every", compare->every,
                          "one frame in N builds an evaluation model (default 5)");
  compare_cmd->add_option("--seed", compare->seed,
                          "seed of the random rigid transforms (default 0)");
  compare_cmd->add_option("--max-translation", compare->max_translation_m,
                          "their translation range, m (default 0.5)");
  compare_cmd->add_option("--json", compare->out_json, "also write the figures as JSON");
  compare_cmd->add_flag("--use-noisy-poses", compare->use_noisy_poses,
                        "build the evaluation models with posebench.json's perturbed camera "
                        "trajectory instead of the exact poses (structure-from-motion drift)");
  compare_cmd->add_option("--max-hypotheses", compare->max_hypotheses,
                          "hypotheses kept per model after the correlation (default 10000)");
  compare_cmd->add_option("--threads", compare->threads, "threads, 0 = one per core");
  compare_cmd->add_flag("--quiet", compare->quiet, "no progress bar");
  compare_cmd->callback([&run, compare] {
    run = [compare] {
      posebench::pipelines::RunCompareModels(*compare, std::cout);
      return 0;
    };
  });
}

}  // namespace posebench::cli
