#pragma once
// The recognition methods the jobs know, in one place: `train --method NAME` makes a models folder
// of that method (its models.json names the method and its settings) and `recognize` loads any
// folder as a recognizer::Method, so that the jobs, suites and reports never branch on the method.
// mopg / mog6d: recognizer/recognizer.h (seeds 001 / 000); ppf: recognizer/ppf/ppf.h; tang:
// recognizer/tang/tang.h (seed 002); liu: recognizer/liu/liu.h (seed 003).

#include <filesystem>
#include <memory>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "core/mesh.h"
#include "pipelines/recognize/recognize.h"
#include "pipelines/recognize/train.h"
#include "recognizer/method.h"

namespace posebench::pipelines {

// Every method name `--method` accepts.
const std::vector<std::string>& MethodNames();
bool IsMethodName(const std::string& name);

// The method of a models folder, from its models.json. Throws InputError naming the file when it
// is missing, not JSON or names no known method.
std::string MethodOfModels(const std::filesystem::path& models_dir);

// The models of the folder (those of options.obj_ids when given) behind the interface, with the
// recognize options that apply to the method. Throws InputError for a setting the method does not
// have (e.g. --verify-starts for ppf), naming the flag.
// Without --min-fit (options.min_fit < 0) and with verification, the threshold the folder was
// calibrated with in clutter at training (fit_calibration.h), when it has one.
std::unique_ptr<recognizer::Method> LoadMethod(const RecognizeOptions& options);
// options with that calibrated min_fit filled in (what LoadMethod uses).
RecognizeOptions WithCalibratedMinFit(const RecognizeOptions& options);

// The PPF method trained from meshes in memory, obj_id -> mesh (each in the frame its poses are to
// be given in), with the settings of `train --method ppf`: what the Python module trains.
std::unique_ptr<recognizer::Method> TrainPpfMethod(
    const std::vector<std::pair<int, std::shared_ptr<const Mesh>>>& meshes, int threads);

// The MoG method of trained models with the settings of `recognize` that apply (LoadMethod's for a
// mopg / mog6d folder).
std::unique_ptr<recognizer::Method> MakeMogMethodFor(recognizer::Vocabulary vocabulary,
                                                     std::vector<recognizer::ObjectModel> models,
                                                     const RecognizeOptions& options);

// One object trained from views in memory.
struct MemoryTrainingObject {
  int obj_id = 0;
  std::string name;
  std::shared_ptr<const Mesh> mesh_in_model;  // BOP model frame: surface and extent
  std::vector<TrainingView> views;            // in order
};
// The MoG method trained from views in memory as `train` trains from a dataset (TrainMogModels
// with its threshold calibration), without the fit calibration in clutter (recognize's min_fit
// then, else the verification's default), recognizing with `recognize`'s settings. What the
// Python module's train_mopg does.
std::unique_ptr<recognizer::Method> TrainMogMethod(const std::vector<MemoryTrainingObject>& objects,
                                                   const TrainOptions& options,
                                                   const RecognizeOptions& recognize,
                                                   TrainSummary* summary);

namespace internal {
// `train --method ppf`: one PPF model per object of the dataset's models/ (the meshes; no frames
// are needed), written with a models.json.
TrainSummary RunTrainPpf(const TrainOptions& options, std::ostream* log);
// `train --method tang`: one seed-002 model per object from the dataset's views (train_tang.cc).
TrainSummary RunTrainTang(const TrainOptions& options, std::ostream* log);
// `train --method liu`: seed 003's encoder and databases from the dataset's views (train_liu.cc).
TrainSummary RunTrainLiu(const TrainOptions& options, std::ostream* log);
// recognize --save-models: the models of a learning MoG method as they are now, the vocabulary and
// models.json of options.models_dir with a "learned" record, in options.learned_models_dir.
void SaveLearnedModels(const recognizer::Method& method, const RecognizeOptions& options,
                       const RecognizeSummary& summary);
}  // namespace internal

}  // namespace posebench::pipelines
