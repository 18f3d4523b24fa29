// The `aerograsp._aerograsp` Python extension (pybind11): models, calibrations, captures, the
// detector and the build, with numpy arrays in and out. aerograsp/__init__.py re-exports it.
//
// Errors: aerograsp::Error -> aerograsp.Error (RuntimeError), UsageError -> aerograsp.UsageError
// (Error and ValueError), CancelledError -> KeyboardInterrupt; messages are the CLI's.
// Options are dicts of the OptionRegistry's names, applied as a JSON config file is.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "io/calibration.h"
#include "io/capture.h"
#include "io/error.h"
#include "io/matrix.h"
#include "io/model.h"
#include "io/model_export.h"
#include "io/model_io.h"
#include "io/options.h"
#include "io/progress.h"
#include "modeling/build.h"
#include "modeling/grasp/grasp.h"
#include "modeling/runtime/detector.h"

namespace py = pybind11;

namespace aerograsp {
namespace {

PyObject* g_error = nullptr;
PyObject* g_usage_error = nullptr;

// ---- JSON <-> Python ------------------------------------------------------------------------

py::object JsonToPy(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null:
      return py::none();
    case nlohmann::json::value_t::boolean:
      return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer:
      return py::int_(j.get<long long>());
    case nlohmann::json::value_t::number_unsigned:
      return py::int_(j.get<unsigned long long>());
    case nlohmann::json::value_t::number_float:
      return py::float_(j.get<double>());
    case nlohmann::json::value_t::string:
      return py::str(j.get<std::string>());
    case nlohmann::json::value_t::array: {
      py::list list;
      for (const auto& v : j) list.append(JsonToPy(v));
      return std::move(list);
    }
    case nlohmann::json::value_t::object: {
      py::dict dict;
      for (auto it = j.begin(); it != j.end(); ++it) dict[py::str(it.key())] = JsonToPy(it.value());
      return std::move(dict);
    }
    default:
      return py::none();
  }
}

// Option values: bool, int, float, str (numpy scalars through .item()), nested dicts.
nlohmann::json PyToJson(py::handle h, const std::string& key) {
  if (h.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
  if (py::isinstance<py::int_>(h)) return h.cast<long long>();
  if (py::isinstance<py::float_>(h)) return h.cast<double>();
  if (py::isinstance<py::str>(h)) return h.cast<std::string>();
  if (py::isinstance<py::dict>(h)) {
    nlohmann::json j = nlohmann::json::object();
    for (auto item : h.cast<py::dict>()) {
      j[py::str(item.first).cast<std::string>()] =
          PyToJson(item.second, py::str(item.first).cast<std::string>());
    }
    return j;
  }
  if (py::hasattr(h, "item") && py::hasattr(h, "dtype")) return PyToJson(h.attr("item")(), key);
  throw UsageError("options: option '" + key + "': cannot use a value of type " +
                   py::str(py::type::handle_of(h).attr("__name__")).cast<std::string>());
}

// Applies an options dict ({"detect.match_ratio": 0.8} or {"detect": {"match_ratio": 0.8}})
// through the registry, with the messages a config file gets ("options: unknown option ...").
void ApplyOptions(const OptionRegistry& registry, const py::object& options) {
  if (options.is_none()) return;
  if (!py::isinstance<py::dict>(options)) throw UsageError("options: must be a dict");
  registry.FromJson(PyToJson(options, ""), "options");
}

void ThrowIfFailed(bool ok, const std::string& error) {
  if (!ok) throw UsageError(error);
}

// ---- numpy helpers --------------------------------------------------------------------------

// A read-only numpy view of memory owned by `owner` (kept alive by the array).
template <typename T>
py::array View(const T* data, std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides,
               py::handle owner) {
  py::array a(py::dtype::of<T>(), std::move(shape), std::move(strides), data, owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// A numpy array sharing a cv::Mat's buffer (the Mat's reference count keeps it alive).
py::array MatToArray(const cv::Mat& mat, bool writeable = true) {
  if (mat.depth() != CV_8U && mat.depth() != CV_32F && mat.depth() != CV_64F) {
    throw Error("cannot convert an OpenCV matrix of depth " + std::to_string(mat.depth()));
  }
  if (mat.empty()) return py::array_t<uint8_t>(std::vector<py::ssize_t>{0, 0});
  auto* held = new cv::Mat(mat);
  py::capsule owner(held, [](void* p) { delete static_cast<cv::Mat*>(p); });
  std::vector<py::ssize_t> shape = {mat.rows, mat.cols};
  std::vector<py::ssize_t> strides = {static_cast<py::ssize_t>(mat.step[0]),
                                      static_cast<py::ssize_t>(mat.elemSize())};
  if (mat.channels() > 1) {
    shape.push_back(mat.channels());
    strides.push_back(static_cast<py::ssize_t>(mat.elemSize1()));
  }
  const py::dtype dtype = mat.depth() == CV_8U    ? py::dtype::of<uint8_t>()
                          : mat.depth() == CV_32F ? py::dtype::of<float>()
                                                  : py::dtype::of<double>();
  py::array a(dtype, shape, strides, held->data, owner);
  if (!writeable) {
    py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  }
  return a;
}

// A uint8 image (H x W grey or H x W x 3 BGR) as a cv::Mat on the array's buffer (no copy when
// it is C-contiguous; `keep` holds the array the Mat points into).
cv::Mat ImageToMat(const py::array& image, const char* what, py::object* keep) {
  if (!image.dtype().is(py::dtype::of<uint8_t>())) {
    throw py::value_error(std::string(what) + ": expected a uint8 image, got dtype " +
                          py::str(image.dtype()).cast<std::string>());
  }
  if (!(image.ndim() == 2 || (image.ndim() == 3 && image.shape(2) == 3))) {
    throw py::value_error(std::string(what) +
                          ": expected an H x W (grey) or H x W x 3 (BGR) image");
  }
  auto c = py::array_t<uint8_t, py::array::c_style>::ensure(image);
  if (!c) throw py::error_already_set();
  *keep = c;
  return cv::Mat(static_cast<int>(c.shape(0)), static_cast<int>(c.shape(1)),
                 image.ndim() == 2 ? CV_8UC1 : CV_8UC3, const_cast<uint8_t*>(c.data()));
}

Eigen::Matrix3d KMatrix(const CameraIntrinsics& c) { return ToEigen(c.K()); }

// ---- progress and cancellation ---------------------------------------------------------------

// Forwards BuildModel's progress to a Python callable (stage, done, total) with the GIL held and
// checks for Ctrl-C there (see also SigintCancel); its messages go to the `aerograsp` logger
// (logging.INFO). The first Python exception (KeyboardInterrupt from the signal check, or one the
// callable or the logger raised) cancels the build; build() raises it once BuildModel returned.
class PyProgress : public Progress {
 public:
  explicit PyProgress(py::object callback) : callback_(std::move(callback)) {}
  ~PyProgress() override {
    py::gil_scoped_acquire gil;
    callback_ = py::object();
    error_.reset();
  }

  void BeginStage(const std::string& stage, size_t total) override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stage_ = stage;
      total_ = total;
    }
    Call(stage, 0, total);
  }
  void Advance(size_t done) override {
    std::string stage;
    size_t total;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stage = stage_;
      total = total_;
    }
    Call(stage, done, total);
  }

  void Message(const std::string& text) override {
    py::gil_scoped_acquire gil;
    try {
      py::module_::import("logging").attr("getLogger")("aerograsp").attr("info")(text);
    } catch (py::error_already_set& e) {
      if (!error_) error_ = std::make_unique<py::error_already_set>(std::move(e));
      RequestCancel();
    }
  }

  // Raises the stored Python exception, if any (GIL held).
  void RaiseIfFailed() {
    if (error_) {
      auto e = std::move(error_);
      error_.reset();
      e->restore();
      throw py::error_already_set();
    }
  }

 private:
  void Call(const std::string& stage, size_t done, size_t total) {
    if (cancelled()) return;
    py::gil_scoped_acquire gil;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (!callback_.is_none()) callback_(stage, done, total);
    } catch (py::error_already_set& e) {
      if (!error_) error_ = std::make_unique<py::error_already_set>(std::move(e));
      RequestCancel();
    }
  }

  py::object callback_;
  std::unique_ptr<py::error_already_set> error_;
  std::mutex mutex_;
  std::string stage_;
  size_t total_ = 0;
};

// Ctrl-C during a build on the main thread: while it runs, SIGINT also requests the build's
// cancellation at once (workers check it between units of work), then calls Python's own handler,
// which build() runs with PyErr_CheckSignals once BuildModel has stopped (KeyboardInterrupt).
// Left alone when SIGINT is not Python's (ignored, default) or off the main thread.
std::atomic<Progress*> g_sigint_target{nullptr};
struct sigaction g_previous_sigint;

void OnSigint(int sig) {
  if (Progress* p = g_sigint_target.load()) p->RequestCancel();
  if (g_previous_sigint.sa_flags & SA_SIGINFO) {
    if (g_previous_sigint.sa_sigaction) g_previous_sigint.sa_sigaction(sig, nullptr, nullptr);
  } else if (g_previous_sigint.sa_handler != SIG_DFL && g_previous_sigint.sa_handler != SIG_IGN) {
    g_previous_sigint.sa_handler(sig);
  }
}

class SigintCancel {
 public:
  explicit SigintCancel(Progress* progress) {
    const py::module_ threading = py::module_::import("threading");
    if (!threading.attr("current_thread")().is(threading.attr("main_thread")())) return;
    struct sigaction current;
    if (sigaction(SIGINT, nullptr, &current) != 0) return;
    if (!(current.sa_flags & SA_SIGINFO) &&
        (current.sa_handler == SIG_DFL || current.sa_handler == SIG_IGN ||
         current.sa_handler == OnSigint)) {  // OnSigint: a build inside a build's callable.
      return;
    }
    g_previous_sigint = current;
    g_sigint_target.store(progress);
    struct sigaction ours = current;
    ours.sa_flags &= ~SA_SIGINFO;
    ours.sa_handler = OnSigint;
    installed_ = sigaction(SIGINT, &ours, nullptr) == 0;
  }
  ~SigintCancel() {
    if (!installed_) return;
    sigaction(SIGINT, &g_previous_sigint, nullptr);
    g_sigint_target.store(nullptr);
  }

 private:
  bool installed_ = false;
};

// ---- the Python classes ----------------------------------------------------------------------

struct PyCapture {
  std::unique_ptr<Capture> capture;
};

std::unique_ptr<PyCapture> ReadCapture(const std::string& path, const py::object& options) {
  OptionRegistry registry;
  CaptureOptions capture_options;
  capture_options.Register(&registry);
  ApplyOptions(registry, options);
  std::string error;
  ThrowIfFailed(capture_options.Check(&error), error);
  auto result = std::make_unique<PyCapture>();
  py::gil_scoped_release release;
  result->capture = Capture::Open(path, capture_options);
  return result;
}

py::dict GraspDict(const Grasp& g) {
  py::dict d;
  d["name"] = g.name;
  d["object_from_grasp"] = g.ObjectFromGrasp();
  d["position_m"] = g.position_in_object;
  d["approach"] = g.approach_in_object;
  d["closing"] = g.closing_in_object;
  d["opening_width_m"] = g.opening_width_m;
  d["approach_distance_m"] = g.approach_distance_m;
  d["quality"] = g.quality;
  return d;
}

// The models of a Detector: Model objects or paths of .agm files.
std::vector<Model> ModelList(const py::iterable& models) {
  std::vector<Model> list;
  for (py::handle h : models) {
    if (py::isinstance<py::str>(h)) {
      const std::string path = h.cast<std::string>();
      py::gil_scoped_release release;
      list.push_back(ReadModel(path));
    } else {
      list.push_back(h.cast<const Model&>());
    }
  }
  return list;
}

class PyDetector {
 public:
  PyDetector(const py::iterable& models, const StereoCalibration& calibration,
             const py::object& options) {
    OptionRegistry registry;
    DetectOptions detect;
    detect.Register(&registry);
    ApplyOptions(registry, options);
    std::string error;
    ThrowIfFailed(detect.Check(&error), error);
    std::vector<Model> list = ModelList(models);
    py::gil_scoped_release release;
    detector_ = std::make_unique<Detector>(std::move(list), calibration, detect);
  }

  std::vector<Detection> Detect(const py::array& left, const py::array& right,
                                const std::string& name) {
    py::object keep_left, keep_right;
    const cv::Mat l = ImageToMat(left, "left", &keep_left);
    const cv::Mat r = ImageToMat(right, "right", &keep_right);
    FrameDetections result;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);  // A Detector serves one stream at a time.
      result = detector_->Process(name, l, r);
    }
    last_rectify_ms_ = result.rectify_ms;
    last_frame_ms_ = result.total_ms;
    return std::move(result.detections);
  }

  void Reset() {
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex_);
    detector_->Reset();
  }
  Detector& detector() { return *detector_; }
  double last_frame_ms() const { return last_frame_ms_; }
  double last_rectify_ms() const { return last_rectify_ms_; }

 private:
  std::unique_ptr<Detector> detector_;
  std::mutex mutex_;
  double last_frame_ms_ = 0, last_rectify_ms_ = 0;
};

Model Build(const std::string& capture_path, const py::object& options,
            const py::object& progress) {
  OptionRegistry registry;
  CaptureOptions capture_options;
  BuildOptions build_options;
  capture_options.Register(&registry);
  build_options.Register(&registry);
  ApplyOptions(registry, options);
  std::string error;
  ThrowIfFailed(build_options.Check(&error) && capture_options.Check(&error), error);
  if (!progress.is_none() && !PyCallable_Check(progress.ptr())) {
    throw py::type_error("progress must be a callable (stage, done, total) or None");
  }
  PyProgress sink(progress);
  std::optional<BuildResult> result;
  SigintCancel sigint(&sink);
  try {
    py::gil_scoped_release release;
    const auto capture = Capture::Open(capture_path, capture_options);
    for (const std::string& warning : capture->warnings()) sink.Message("warning: " + warning);
    result.emplace(BuildModel(*capture, build_options, &sink));
  } catch (const CancelledError&) {
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();  // Ctrl-C.
    sink.RaiseIfFailed();  // The KeyboardInterrupt or the callable's own exception.
    throw;
  }
  sink.RaiseIfFailed();
  return std::move(result->model);
}

std::string DetectionRepr(const Detection& d) {
  std::string s = "<Detection " + d.model + (d.found ? " found" : " not found");
  if (d.found) {
    char buf[160];
    std::snprintf(buf, sizeof(buf), ", t = (%.3f, %.3f, %.3f) m, %d inliers",
                  d.camera_from_object(0, 3), d.camera_from_object(1, 3),
                  d.camera_from_object(2, 3), d.inliers);
    s += buf;
  }
  return s + ">";
}

}  // namespace
}  // namespace aerograsp

// One binding after another (errors, calibration, grasps, models, captures, the detector, build):
// the Python API's table of contents, longer than 120 lines on purpose; its helpers are above.
PYBIND11_MODULE(_aerograsp, m) {
  using namespace aerograsp;
  m.doc() = "aerograsp: metric 3D feature models from stereo captures, and their detection.";
  m.attr("__version__") = AEROGRASP_VERSION;

  // Error(RuntimeError), UsageError(Error, ValueError); both named as aerograsp's.
  g_error = PyErr_NewExceptionWithDoc(
      "aerograsp.Error",
      "A failed operation: bad input file, capture or model (the CLI's exit code 1).",
      PyExc_RuntimeError, nullptr);
  py::object bases = py::make_tuple(py::handle(g_error), py::handle(PyExc_ValueError));
  g_usage_error = PyErr_NewExceptionWithDoc(
      "aerograsp.UsageError",
      "A bad option: unknown name, wrong type or out of range (the CLI's exit code 2).",
      bases.ptr(), nullptr);
  m.attr("Error") = py::handle(g_error);
  m.attr("UsageError") = py::handle(g_usage_error);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const CancelledError& e) {
      PyErr_SetString(PyExc_KeyboardInterrupt, e.what());
    } catch (const UsageError& e) {
      PyErr_SetString(g_usage_error, e.what());
    } catch (const Error& e) {
      PyErr_SetString(g_error, e.what());
    } catch (const cv::Exception& e) {
      PyErr_SetString(g_error, ("OpenCV: " + std::string(e.what())).c_str());
    }
  });

  // ---- StereoCalibration ----
  py::class_<StereoCalibration>(m, "StereoCalibration",
                                "A stereo rig: both cameras' intrinsics and right_from_left "
                                "(x_right = R x_left + T, T in metres). Read-only.")
      .def_static("read", &ReadCalibrationYaml, py::arg("path"),
                  py::call_guard<py::gil_scoped_release>(),
                  "Reads an aerograsp calibration.yaml. Raises Error naming the file.")
      .def_property_readonly(
          "left_size",
          [](const StereoCalibration& c) { return py::make_tuple(c.left.width, c.left.height); },
          "Left image size (width, height), px.")
      .def_property_readonly(
          "right_size",
          [](const StereoCalibration& c) { return py::make_tuple(c.right.width, c.right.height); },
          "Right image size (width, height), px.")
      .def_property_readonly(
          "left_K", [](const StereoCalibration& c) { return KMatrix(c.left); },
          "Left camera matrix (3x3).")
      .def_property_readonly(
          "right_K", [](const StereoCalibration& c) { return KMatrix(c.right); },
          "Right camera matrix (3x3).")
      .def_property_readonly(
          "left_distortion", [](const StereoCalibration& c) { return c.left.distortion; },
          "Left distortion, OpenCV order k1 k2 p1 p2 [k3 [k4 k5 k6]] (may be empty).")
      .def_property_readonly(
          "right_distortion", [](const StereoCalibration& c) { return c.right.distortion; },
          "Right distortion, OpenCV order (may be empty).")
      .def_property_readonly(
          "R", [](const StereoCalibration& c) { return ToEigen(c.right_from_left_R); },
          "Rotation right_from_left (3x3).")
      .def_property_readonly(
          "T",
          [](const StereoCalibration& c) {
            return Eigen::Vector3d(c.right_from_left_t[0], c.right_from_left_t[1],
                                   c.right_from_left_t[2]);
          },
          "Translation right_from_left, metres (about (-baseline, 0, 0) for a horizontal rig).")
      .def_property_readonly("baseline_m", &StereoCalibration::BaselineM, "Baseline |T|, metres.")
      .def_readonly("source", &StereoCalibration::source, "File(s) it was read from.")
      .def("__repr__", [](const StereoCalibration& c) {
        return "<StereoCalibration " + std::to_string(c.left.width) + "x" +
               std::to_string(c.left.height) + ", baseline " +
               std::to_string(1000 * c.BaselineM()) + " mm>";
      });

  // ---- Grasp ----
  py::class_<Grasp>(m, "Grasp",
                    "A parallel-gripper grasp in the object frame (z = approach, x = closing). "
                    "Model.grasps returns copies: edit a model with add_grasp/remove_grasp.")
      .def_readonly("name", &Grasp::name, "Unique name in the model.")
      .def_readonly("position_m", &Grasp::position_in_object, "Centre between the fingertips, m.")
      .def_readonly("approach", &Grasp::approach_in_object, "Approach axis (unit).")
      .def_readonly("closing", &Grasp::closing_in_object, "Closing axis (unit).")
      .def_readonly("opening_width_m", &Grasp::opening_width_m,
                    "Gripper opening before closing, m.")
      .def_readonly("approach_distance_m", &Grasp::approach_distance_m, "Pre-grasp stand-off, m.")
      .def_readonly("quality", &Grasp::quality, "In [0, 1]; negative = not scored.")
      .def_property_readonly("object_from_grasp", &Grasp::ObjectFromGrasp,
                             "4x4 pose of the gripper frame in the object frame.")
      .def("to_dict", &GraspDict, "The grasp as a dict of its fields and object_from_grasp.")
      .def("__repr__", [](const Grasp& g) { return "<Grasp " + g.name + ">"; });

  // ---- Model ----
  py::class_<Model>(m, "Model", "A metric feature model (.agm): points, descriptors, grasps.")
      .def_static("read", &ReadModel, py::arg("path"), py::call_guard<py::gil_scoped_release>(),
                  "Reads and validates a model file. Raises Error naming the file.")
      .def("write", &WriteModel, py::arg("path"), py::call_guard<py::gil_scoped_release>(),
           "Validates the model and writes it atomically. Raises Error naming the file.")
      .def_readwrite("name", &Model::name, "Object name.")
      .def_property_readonly(
          "points",
          [](py::object self) {
            const Model& model = self.cast<const Model&>();
            return View(model.points_in_object.empty() ? nullptr : model.points_in_object[0].data(),
                        {static_cast<py::ssize_t>(model.num_points()), 3},
                        {sizeof(Eigen::Vector3f), sizeof(float)}, self);
          },
          "Points in the object frame, (N, 3) float32 metres (a read-only view).")
      .def_property_readonly(
          "colors",
          [](py::object self) {
            const Model& model = self.cast<const Model&>();
            return View(model.colors.empty() ? nullptr : model.colors[0].data(),
                        {static_cast<py::ssize_t>(model.colors.size()), 3}, {3, 1}, self);
          },
          "Point colours, (N, 3) uint8 RGB (a read-only view).")
      .def_property_readonly(
          "observation_counts",
          [](py::object self) {
            const Model& model = self.cast<const Model&>();
            return View(model.observation_counts.data(),
                        {static_cast<py::ssize_t>(model.observation_counts.size())},
                        {sizeof(uint32_t)}, self);
          },
          "Observations per point, (N,) uint32.")
      .def_property_readonly(
          "point_sigma_m",
          [](py::object self) {
            const Model& model = self.cast<const Model&>();
            return View(model.point_sigma_m.data(),
                        {static_cast<py::ssize_t>(model.point_sigma_m.size())}, {sizeof(float)},
                        self);
          },
          "Each point's largest position standard deviation, (N,) float32 metres (empty for "
          "models built before it was stored).")
      .def_property_readonly(
          "descriptors", [](const Model& model) { return MatToArray(model.descriptors, false); },
          "Descriptors, one per row: (M, bytes) uint8 for binary types, (M, n) float32 otherwise "
          "(a read-only view).")
      .def_property_readonly(
          "descriptor_point",
          [](py::object self) {
            const Model& model = self.cast<const Model&>();
            return View(model.descriptor_point.data(),
                        {static_cast<py::ssize_t>(model.descriptor_point.size())},
                        {sizeof(uint32_t)}, self);
          },
          "The point each descriptor row belongs to, (M,) uint32.")
      .def_property_readonly(
          "feature_type",
          [](const Model& model) {
            return model.features.detector + "+" + model.features.descriptor;
          },
          "Feature type DETECTOR+DESCRIPTOR, e.g. 'orb+orb'.")
      .def_property_readonly(
          "bbox",
          [](const Model& model) {
            return py::make_tuple(model.bbox_min_in_object, model.bbox_max_in_object);
          },
          "Bounding box in the object frame (min, max), metres.")
      .def_readonly("calibration", &Model::calibration, "The modeling capture's calibration.")
      .def_property_readonly(
          "grasps", [](const Model& model) { return model.grasps; },
          "The grasps (copies; edit with add_grasp / remove_grasp).")
      .def_property_readonly(
          "statistics", [](const Model& model) { return JsonToPy(model.statistics); },
          "The build summary numbers as a dict (quality report under 'quality').")
      .def_property_readonly(
          "quality",
          [](const Model& model) {
            return model.statistics.contains("quality") ? JsonToPy(model.statistics["quality"])
                                                        : py::object(py::none());
          },
          "The build's quality report as a dict (None when the model has none).")
      .def_property_readonly(
          "build_options", [](const Model& model) { return JsonToPy(model.build_options); },
          "The options the model was built with (registry JSON).")
      .def_property_readonly(
          "views",
          [](const Model& model) {
            py::list views;
            for (const ModelingView& v : model.views) {
              py::dict d;
              d["name"] = v.name;
              d["left_image"] = v.left_image;
              d["right_image"] = v.right_image;
              d["left_rect_from_object"] = v.left_rect_from_object;
              d["cam_from_object"] = v.left_rect_from_object;  // The older key, kept.
              d["num_observations"] = v.num_observations;
              d["mean_reprojection_error_px"] = v.mean_reprojection_error_px;
              views.append(d);
            }
            return views;
          },
          "The modeling views as dicts (name, images, left_rect_from_object 4x4: the rectified "
          "left "
          "camera's pose, also under its older key cam_from_object, ...).")
      .def_readonly("capture_path", &Model::capture_path, "The capture it was built from.")
      .def_readonly("tool_version", &Model::tool_version, "aerograsp version that built it.")
      .def_readonly("created_utc", &Model::created_utc, "Creation time, ISO 8601.")
      .def(
          "summary", [](const Model& model) { return JsonToPy(ModelSummary(model)); },
          "The summary `aerograsp info` prints, as a dict.")
      .def(
          "add_grasp",
          [](Model& model, const std::string& name, const Eigen::Vector3d& position,
             const Eigen::Vector3d& approach, const Eigen::Vector3d& closing, double width,
             double approach_distance) {
            AddGrasp(&model,
                     MakeGrasp(name, position, approach, closing, width, approach_distance));
            return model.grasps.back();
          },
          py::arg("name"), py::arg("position_m"), py::arg("approach"),
          py::arg("closing") = Eigen::Vector3d(1, 0, 0), py::arg("opening_width_m") = 0.08,
          py::arg("approach_distance_m") = 0.1,
          "Adds a grasp (as `aerograsp grasp add`: axes normalised, closing made orthogonal) and "
          "returns it. Raises Error for a taken name or an invalid grasp. Call write() to save.")
      .def(
          "remove_grasp", [](Model& model, const std::string& name) { RemoveGrasp(&model, name); },
          py::arg("name"), "Removes the grasp called name; raises Error listing the grasps.")
      .def("__len__", &Model::num_points, "Number of points.")
      .def("__repr__", [](const Model& model) {
        return "<Model " + model.name + ": " + std::to_string(model.num_points()) + " points, " +
               model.features.detector + "+" + model.features.descriptor + ", " +
               std::to_string(model.grasps.size()) + " grasps>";
      });

  // ---- Capture ----
  py::class_<PyCapture>(m, "Capture", "An opened stereo capture (any layout the CLI reads).")
      .def_property_readonly(
          "calibration", [](const PyCapture& c) { return c.capture->calibration(); },
          "The capture's StereoCalibration.")
      .def_property_readonly(
          "path", [](const PyCapture& c) { return c.capture->path(); }, "The capture's path.")
      .def_property_readonly(
          "format", [](const PyCapture& c) { return c.capture->format(); },
          "Layout and calibration source, e.g. 'folders'.")
      .def_property_readonly(
          "layout", [](const PyCapture& c) { return c.capture->layout(); },
          "Image layout: 'folders', 'flat-pairs', 'side-by-side', 'euroc', ...")
      .def_property_readonly(
          "has_masks", [](const PyCapture& c) { return c.capture->has_masks(); },
          "Whether any image has a mask (see read_masks).")
      .def_property_readonly(
          "warnings", [](const PyCapture& c) { return c.capture->warnings(); },
          "Warnings from opening it (e.g. incomplete masks).")
      .def_property_readonly(
          "frame_names",
          [](const PyCapture& c) {
            std::vector<std::string> names;
            for (size_t i = 0; i < c.capture->size(); ++i)
              names.push_back(c.capture->frame_name(i));
            return names;
          },
          "Frame names, e.g. ['000000.png', ...].")
      .def(
          "__len__", [](const PyCapture& c) { return c.capture->size(); }, "Number of frames.")
      .def(
          "read",
          [](const PyCapture& c, py::ssize_t i) {
            const py::ssize_t n = static_cast<py::ssize_t>(c.capture->size());
            if (i < 0) i += n;
            if (i < 0 || i >= n) throw py::index_error("frame index out of range");
            StereoFrame frame;
            {
              py::gil_scoped_release release;
              frame = c.capture->Read(static_cast<size_t>(i));
            }
            return py::make_tuple(MatToArray(frame.left), MatToArray(frame.right));
          },
          py::arg("i"),
          "Frame i as (left, right) uint8 arrays as stored: H x W grey or H x W x 3 BGR.")
      .def(
          "read_masks",
          [](const PyCapture& c, py::ssize_t i) {
            const py::ssize_t n = static_cast<py::ssize_t>(c.capture->size());
            if (i < 0) i += n;
            if (i < 0 || i >= n) throw py::index_error("frame index out of range");
            StereoFrame frame;
            {
              py::gil_scoped_release release;
              frame = c.capture->Read(static_cast<size_t>(i));
            }
            auto mask = [](const cv::Mat& m) {
              return m.empty() ? py::object(py::none()) : py::object(MatToArray(m));
            };
            return py::make_tuple(mask(frame.left_mask), mask(frame.right_mask));
          },
          py::arg("i"),
          "Frame i's masks (left, right): H x W uint8, 0 = ignore the pixel; None for an image "
          "without one.")
      .def("__repr__", [](const PyCapture& c) {
        return "<Capture " + c.capture->path() + ": " + std::to_string(c.capture->size()) +
               " frames, " + c.capture->format() + ">";
      });
  m.def("read_capture", &ReadCapture, py::arg("path"), py::arg("options") = py::none(),
        "Opens a capture folder or video (Capture::Open). options: capture.* names, e.g. "
        "{'capture.calib_unit': 0.025}. Raises Error naming the file, UsageError for options.");

  // ---- Detection ----
  py::class_<GraspDetection>(m, "GraspDetection", "A model grasp in a detected frame.")
      .def_readonly("name", &GraspDetection::name, "Grasp name.")
      .def_readonly("camera_from_grasp", &GraspDetection::camera_from_grasp,
                    "4x4 gripper pose in the unrectified left camera.")
      .def_readonly("arm_from_grasp", &GraspDetection::arm_from_grasp,
                    "4x4 gripper pose in the arm's base frame.")
      .def_property_readonly(
          "joints_deg",
          [](const GraspDetection& g) {
            constexpr double kDeg = 180.0 / 3.14159265358979323846;
            return Eigen::Vector3d(g.arm.theta1_rad, g.arm.theta2_rad, g.arm.theta3_rad) * kDeg;
          },
          "Arm joint angles theta1..3 for the grasp position, degrees.")
      .def_property_readonly(
          "reachable", [](const GraspDetection& g) { return g.arm.reachable; },
          "Within reach and every joint limit.")
      .def_property_readonly(
          "reason", [](const GraspDetection& g) { return g.arm.reason; },
          "Why not reachable ('' when reachable).")
      .def("__repr__", [](const GraspDetection& g) { return "<GraspDetection " + g.name + ">"; });

  py::class_<Detection>(m, "Detection", "The result of one model in one frame.")
      .def_readonly("model", &Detection::model, "Model name.")
      .def_readonly("found", &Detection::found, "Whether the object was found.")
      .def_readonly("camera_from_object", &Detection::camera_from_object,
                    "4x4 pose in the unrectified left camera (valid when found).")
      .def_readonly("left_rect_from_object", &Detection::left_rect_from_object,
                    "4x4 pose in the rectified left camera.")
      .def_readonly("rotation_std_deg", &Detection::rotation_std_deg,
                    "1-sigma rotation uncertainty, degrees.")
      .def_readonly("translation_std_m", &Detection::translation_std_m,
                    "1-sigma uncertainty of the object origin, metres.")
      .def_readonly("inliers", &Detection::inliers, "Final inliers.")
      .def_readonly("stereo_inliers", &Detection::stereo_inliers,
                    "Final inliers that are stereo pairs.")
      .def_readonly("ransac_inliers", &Detection::ransac_inliers, "PnP RANSAC inliers.")
      .def_readonly("matches", &Detection::matches, "Matches after the ratio test.")
      .def_readonly("candidates", &Detection::candidates, "Left keypoints in the window.")
      .def_readonly("stereo_features", &Detection::stereo_features, "Stereo-consistent pairs.")
      .def_readonly("left_only", &Detection::left_only, "Found by the left-only fallback.")
      .def_readonly("right_only", &Detection::right_only, "Found by the right-only fallback.")
      .def_readonly("reprojection_error_px", &Detection::reprojection_error_px,
                    "Mean left reprojection error of the final inliers, px.")
      .def_property_readonly(
          "window",
          [](const Detection& d) {
            return py::make_tuple(d.window.x, d.window.y, d.window.width, d.window.height);
          },
          "Search window (x, y, w, h) in rectified left pixels.")
      .def_readonly("grasps", &Detection::grasps, "The model's grasps in this frame (when found).")
      .def(
          "to_dict",
          [](const Detection& d, const std::string& frame) {
            return JsonToPy(DetectionToJson(d, frame));
          },
          py::arg("frame") = "", "The JSON line `aerograsp detect` writes, as a dict.")
      .def("__repr__", &DetectionRepr);

  py::class_<PyDetector>(m, "Detector",
                         "The online detector over one stereo stream (stateful: search windows).")
      .def(py::init<const py::iterable&, const StereoCalibration&, const py::object&>(),
           py::arg("models"), py::arg("calibration"), py::arg("options") = py::none(),
           "models: Model objects or .agm paths. options: detect.*, stereo.*, arm.* names. "
           "Raises Error (bad model/calibration) or UsageError (bad options).")
      .def("detect", &PyDetector::Detect, py::arg("left"), py::arg("right"), py::arg("name") = "",
           "Detects every model in a stereo pair (uint8 H x W grey or H x W x 3 BGR, the "
           "calibration's size); one Detection per model, in model order. Releases the GIL.")
      .def("reset", &PyDetector::Reset,
           "Forgets the search windows (the next frame is searched in full).")
      .def_property_readonly("last_frame_ms", &PyDetector::last_frame_ms,
                             "Time of the last detect(), ms.")
      .def_property_readonly(
          "model_names",
          [](PyDetector& d) {
            std::vector<std::string> names;
            for (const Model& model : d.detector().models()) names.push_back(model.name);
            return names;
          },
          "Names of the detector's models, in order.");

  m.def("build", &Build, py::arg("capture_path"), py::arg("options") = py::none(),
        py::arg("progress") = py::none(),
        "Builds a model from a capture (BuildModel) with the GIL released. options: build.*, "
        "features.*, stereo.*, ..., capture.* names. progress(stage, done, total) is called "
        "with the GIL held; Ctrl-C or an exception it raises cancels the build and is raised. "
        "The build's messages go to the logger 'aerograsp' (INFO). "
        "Raises Error when the capture cannot give a model, UsageError for options.");
}
