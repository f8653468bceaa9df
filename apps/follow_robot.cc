// follow_robot: the deployment program. Four threads: camera capture (a V4L2 device, or a video
// file delivered at its frame rate) -> perception (detector + FlowTrack++ on the latest frame, as
// fast as it can) -> control (any of follow_sim's controllers, configured by a robot file, at the
// fixed rate, each box with its age) -> bus I/O (Dynamixel drivers: the newest command out, the
// encoders back), with the drivers' limits and watchdogs and a clean stop on SIGINT. Writes
// trace.csv like the simulator's, control.csv (every step), frames.csv (every perceived frame,
// capture to command) and summary.json (each stage's timing figures).
// It links the robot layer and perception only. --dry-run starts the emulated bus
// (dxl_bus_emulator, beside this program) on a pty and drives it like a real one.
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "variant.h"
#include "pantilt/drivers/transport.h"
#include "pantilt/perception/track_pipeline.h"
#include "pantilt/perception/tracker_config.h"
#include "pantilt/robot/controller_factory.h"
#include "pantilt/robot/dynamixel_robot.h"
#include "pantilt/robot/pipeline.h"
#include "pantilt/robot/robot_loader.h"
#include "pantilt/robot/trace.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using namespace pantilt;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

struct Args {
  std::string input;
  std::string robot = "default";
  std::string controller = "servo";
  std::string solver;        // "": the robot file's mpc.solver
  std::string variant_file;  // "": --controller and --set only
  std::vector<std::string> overrides;
  std::string port;
  int baud_bps = 0;
  bool dry_run = false;
  double duration_s = 0.0;
  std::string video;
  std::string out_dir;
  bool torque_off_on_exit = false;
  std::string tracker = "default";
};


cv::VideoCapture OpenCamera(const std::string& input) {
  cv::VideoCapture cap;
  const bool device = !input.empty() && input.find_first_not_of("0123456789") == std::string::npos;
  if (device) cap.open(std::stoi(input), cv::CAP_V4L2); else cap.open(input);
  if (!cap.isOpened()) throw std::runtime_error("cannot open camera or video '" + input + "'");
  return cap;
}

// The dry run's bus: dxl_bus_emulator as a child process, its servos at the robot's ids, reached
// through a pty like a real USB adapter. Stopped (SIGTERM) when this goes away.
class EmulatorProcess {
 public:
  EmulatorProcess(const robot::RobotConfig& config, const fs::path& link) : link_(link) {
    const fs::path exe = fs::read_symlink("/proc/self/exe").parent_path() / "dxl_bus_emulator";
    if (!fs::is_regular_file(exe)) {
      throw std::runtime_error("--dry-run needs dxl_bus_emulator beside follow_robot: no " +
                               exe.string());
    }
    const auto& r = config.rig;
    std::vector<std::string> args = {
        exe.string(), "--ids", std::to_string(r.pan.id) + "," + std::to_string(r.tilt.id),
        "--wheel-ids", std::to_string(r.wheels.left_id) + "," + std::to_string(r.wheels.right_id),
        "--link", link.string()};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    // A stale link of an earlier dry run in the same folder is the emulator's to replace (it
    // takes over only a link of a dead emulator, never another file).
    if (posix_spawn(&pid_, argv[0], nullptr, nullptr, argv.data(), environ) != 0) {
      throw std::runtime_error("cannot start " + exe.string());
    }
    for (int i = 0; i < 500 && !fs::exists(link); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (!fs::exists(link)) throw std::runtime_error("dxl_bus_emulator did not create " + link.string());
  }
  ~EmulatorProcess() {
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    std::error_code ec;
    fs::remove(link_, ec);
  }
  EmulatorProcess(const EmulatorProcess&) = delete;
  EmulatorProcess& operator=(const EmulatorProcess&) = delete;

 private:
  fs::path link_;
  pid_t pid_ = -1;
};

std::optional<robot::BoxPx> BoxOf(const perception::TrackPipelineResult& r) {
  if (!r.box_px) return std::nullopt;
  return robot::BoxPx{static_cast<double>(r.box_px->x), static_cast<double>(r.box_px->y),
                      static_cast<double>(r.box_px->width), static_cast<double>(r.box_px->height)};
}

void Check(const drivers::Status& status) {
  if (!status.ok()) throw std::runtime_error("dynamixel " + status.message());
}

double ThreadCpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The messages between the stages.
struct CapturedFrame {
  cv::Mat bgr;
  std::uint64_t index = 0;
  double capture_t_s = 0.0;
  double video_ms = 0.0;  // the camera's (or file's) own timestamp
};
struct CommandMessage {
  control::Command command;
  std::optional<std::uint64_t> frame;  // the frame whose box the command was computed from
};

// One perceived frame: frames.csv.
struct PerceivedFrame {
  std::uint64_t index = 0;
  double capture_t_s = 0.0, video_ms = 0.0, start_t_s = 0.0, end_t_s = 0.0;
  std::uint64_t skipped_before = 0;  // captured frames perception never saw (it was busy)
  std::string state;
  bool has_box = false;
};

// One control step: control.csv.
struct StepRecord {
  double tick_s = 0.0, woke_t_s = 0.0, compute_ms = 0.0, box_age_ms = kNaN;
  bool overrun = false;
  std::optional<std::uint64_t> frame;
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
};

// The figures of each stage thread, filled by that thread only.
struct StageReport {
  robot::StageTiming timing;
  double cpu_s = 0.0;
  std::string priority = "normal";
  nlohmann::ordered_json Json() const {
    nlohmann::ordered_json j = timing.Json();
    j["thread_cpu_s"] = cpu_s;
    j["priority"] = priority;
    return j;
  }
};

std::string RealTime(int priority) {
  std::string why;
  if (robot::RequestRealTimePriority(priority, &why)) return "SCHED_FIFO " + std::to_string(priority);
  return "normal (SCHED_FIFO refused: " + why + ")";
}

// The four stages. Each thread owns its report and its records; the mailboxes are all they
// share. Control runs at the fixed rate; capture at the camera's (a video file at its frame
// rate, as a camera would deliver it); perception as fast as it can on the latest frame; the bus
// thread writes each newest command and reads the encoders back.
class Pipeline {
 public:
  Pipeline(const robot::RobotConfig& config, control::Controller* controller,
           cv::VideoCapture* camera, bool pace_as_camera, perception::TrackPipeline* tracker,
           robot::DynamixelRobot* motors, std::optional<cv::VideoWriter>* video, double duration_s,
           const fs::path& control_csv)
      : config_(config), controller_(controller), camera_(camera), pace_(pace_as_camera),
        tracker_(tracker), motors_(motors), video_(video), duration_s_(duration_s),
        control_csv_(control_csv) {
    if (!control_csv_) throw std::runtime_error("cannot write " + control_csv.string());
    control_csv_ << "step,tick_s,wake_late_ms,compute_ms,overrun,frame,box_age_ms\n";
  }

  void Run() {
    readings_.Put(motors_->Read(clock_.Now_s()));
    std::thread capture([&] { Capture(); });
    std::thread perceive([&] { Perceive(); });
    std::thread bus([&] { Bus(); });
    control_.priority = RealTime(60);
    robot::PeriodicLoop loop(&clock_, config_.control_period_s());
    const double cpu0 = ThreadCpu_s();
    loop.Run([&](double tick) { return ControlStep(tick); });
    control_.cpu_s = ThreadCpu_s() - cpu0;
    control_.timing = loop.timing();
    wake_late_ms_ = loop.wake_late_ms();
    stop_ = true;
    commands_.Close();
    bus.join();
    capture.join();
    perceive.join();
    for (std::size_t i = 0; i < steps_.size(); ++i) steps_[i].overrun = i < overrun_flags_.size() && overrun_flags_[i];
    control_csv_.close();
    if (!control_csv_) throw std::runtime_error("cannot write control.csv");
  }

  double now_s() const { return clock_.Now_s(); }
  bool final_stop_sent() const { return final_stop_sent_; }
  const std::vector<robot::TraceRow>& rows() const { return rows_; }
  nlohmann::ordered_json Summary() const;
  void WriteFramesCsv(const fs::path& path) const;

 private:
  void Capture() {
    capture_.priority = "normal";
    const double cpu0 = ThreadCpu_s();
    const double fps = camera_->get(cv::CAP_PROP_FPS);
    const double frame_period_s = pace_ && fps > 0.0 ? 1.0 / fps : 0.0;
    const double t0 = clock_.Now_s();
    cv::Mat frame;
    for (std::uint64_t k = 0; !stop_ && !g_stop; ++k) {
      if (frame_period_s > 0.0) clock_.SleepUntil(t0 + static_cast<double>(k) * frame_period_s);
      const double start = clock_.Now_s();
      if (!camera_->read(frame) || frame.empty()) break;  // end of the video, or the camera died
      const double captured = clock_.Now_s();
      if (frame.cols != config_.camera.width_px || frame.rows != config_.camera.height_px) {
        cv::resize(frame, frame, cv::Size(config_.camera.width_px, config_.camera.height_px));
      }
      frames_.Put(CapturedFrame{frame.clone(), k, captured, camera_->get(cv::CAP_PROP_POS_MSEC)});
      capture_.timing.Add(start, clock_.Now_s() - start);
    }
    frames_.Close();
    capture_.cpu_s = ThreadCpu_s() - cpu0;
  }

  void Perceive() {
    const double cpu0 = ThreadCpu_s();
    std::uint64_t seen = 0;
    while (auto next = frames_.WaitNewer(seen)) {
      if (stop_) break;
      CapturedFrame& f = next->first;
      PerceivedFrame row{f.index, f.capture_t_s, f.video_ms, clock_.Now_s(), 0.0,
                         next->second - seen - 1, "", false};
      seen = next->second;
      const perception::TrackPipelineResult track = tracker_->Update(f.bgr);
      row.end_t_s = clock_.Now_s();
      tracked_.Put(robot::TrackedFrame{f.index, f.capture_t_s, BoxOf(track), track.score});
      row.state = track.state;
      row.has_box = track.box_px.has_value();
      perception_.timing.Add(row.start_t_s, row.end_t_s - row.start_t_s);
      perceived_.push_back(row);
      if (*video_) {
        if (track.box_px) cv::rectangle(f.bgr, *track.box_px, cv::Scalar(0, 255, 0), 2);
        cv::putText(f.bgr, track.state, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.7, {0, 0, 255}, 2);
        (*video_)->write(f.bgr);
      }
    }
    perception_.cpu_s = ThreadCpu_s() - cpu0;
    perception_done_ = true;
  }

  bool ControlStep(double tick) {
    const double t = clock_.Now_s();
    if (g_stop || (duration_s_ > 0.0 && t >= duration_s_) || perception_done_) return false;
    const auto readings = readings_.Latest();
    const auto tracked = tracked_.Latest();
    std::optional<robot::TrackedFrame> frame;
    if (tracked) frame = tracked->first;
    const control::Observation obs =
        robot::ObservationAt(config_, t, frame, readings ? readings->first : robot::ActuatorReadings{});
    const control::Command cmd = controller_->Compute(obs);
    CommandMessage message{cmd, std::nullopt};
    if (frame) message.frame = frame->frame;
    commands_.Put(message);
    const double done = clock_.Now_s();
    StepRecord row;
    row.tick_s = tick;
    row.woke_t_s = t;
    row.compute_ms = 1e3 * (done - t);
    row.frame = message.frame;
    if (frame && obs.valid) row.box_age_ms = 1e3 * obs.age_s;
    rows_.push_back(robot::ObservedTraceRow(config_, obs, cmd, controller_->diagnostics(), row.compute_ms));
    overrun_flags_.push_back(done > tick + config_.control_period_s());
    control_csv_ << steps_.size() << ',' << tick << ',' << 1e3 * (t - tick) << ',' << row.compute_ms
                 << ',' << overrun_flags_.back() << ',';
    if (row.frame) control_csv_ << *row.frame;
    control_csv_ << ',' << row.box_age_ms << '\n';
    if (steps_.size() % 20 == 0) control_csv_.flush();  // a SIGINT'd run keeps what it did
    steps_.push_back(row);
    return true;
  }

  void Bus() {
    bus_.priority = RealTime(59);
    const double cpu0 = ThreadCpu_s();
    std::uint64_t seen = 0;
    std::optional<std::uint64_t> last_frame;
    while (auto next = commands_.WaitNewer(seen)) {
      skipped_commands_ += next->second - seen - 1;
      seen = next->second;
      // Encoders first: the drivers refuse a command on stale joint state, and control gets
      // readings taken just before the command it will see applied.
      const double start = clock_.Now_s();
      readings_.Put(motors_->Read(start));
      (void)motors_->Command(clock_.Now_s(), next->first.command);  // refused: motors stopped
      const double written = clock_.Now_s();
      bus_.timing.Add(start, written - start);
      const auto& frame = next->first.frame;
      if (frame && frame != last_frame) first_command_t_s_.emplace_back(*frame, written);
      last_frame = frame;
    }
    // Clean stop, at once (not after perception has finished its frame): fresh readings, so that
    // the drivers' stale-state check passes, then zero velocity (the limit layer ramps nothing
    // here: a stop is what the motors must do now).
    const double t = clock_.Now_s();
    (void)motors_->Read(t);
    (void)motors_->Command(t, control::Command{});
    final_stop_sent_ = !motors_->failures().last_command_failed;
    bus_.cpu_s = ThreadCpu_s() - cpu0;
  }

  const robot::RobotConfig& config_;
  control::Controller* controller_;
  cv::VideoCapture* camera_;
  bool pace_;
  perception::TrackPipeline* tracker_;
  robot::DynamixelRobot* motors_;
  std::optional<cv::VideoWriter>* video_;
  double duration_s_;
  std::ofstream control_csv_;
  robot::SteadyClock clock_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> perception_done_{false};
  robot::Mailbox<CapturedFrame> frames_;
  robot::Mailbox<robot::TrackedFrame> tracked_;
  robot::Mailbox<CommandMessage> commands_;
  robot::Mailbox<robot::ActuatorReadings> readings_;
  StageReport capture_, perception_, control_, bus_;
  std::vector<double> wake_late_ms_;
  std::vector<PerceivedFrame> perceived_;                        // perception thread
  std::vector<StepRecord> steps_;                                // control thread
  std::vector<bool> overrun_flags_;                               // control thread
  std::vector<robot::TraceRow> rows_;                             // control thread
  std::vector<std::pair<std::uint64_t, double>> first_command_t_s_;  // bus thread
  std::uint64_t skipped_commands_ = 0;                            // bus thread
  bool final_stop_sent_ = false;                                  // bus thread
};

// Capture to the first command computed from that frame's box reaching the bus, per frame.
std::map<std::uint64_t, double> FirstCommands(const std::vector<std::pair<std::uint64_t, double>>& v) {
  std::map<std::uint64_t, double> out;
  for (const auto& [frame, t] : v) out.emplace(frame, t);
  return out;
}

void Pipeline::WriteFramesCsv(const fs::path& path) const {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path.string());
  out << "frame,capture_t_s,video_ms,perceive_start_t_s,perceive_end_t_s,track_ms,skipped_before,"
         "tracker_state,has_box,first_command_t_s,capture_to_command_ms\n";
  const auto commanded = FirstCommands(first_command_t_s_);
  for (const PerceivedFrame& f : perceived_) {
    out << f.index << ',' << f.capture_t_s << ',' << f.video_ms << ',' << f.start_t_s << ','
        << f.end_t_s << ',' << 1e3 * (f.end_t_s - f.start_t_s) << ',' << f.skipped_before << ','
        << f.state << ',' << f.has_box << ',';
    const auto it = commanded.find(f.index);
    if (it != commanded.end()) out << it->second << ',' << 1e3 * (it->second - f.capture_t_s);
    else out << ',';  // superseded by a newer box before a control step took it
    out << '\n';
  }
  if (!out.flush()) throw std::runtime_error("cannot write " + path.string());
}

nlohmann::ordered_json Pipeline::Summary() const {
  const auto commanded = FirstCommands(first_command_t_s_);
  std::vector<double> latency_ms, age_ms, track_ms;
  std::uint64_t skipped = 0;
  for (const PerceivedFrame& f : perceived_) {
    const auto it = commanded.find(f.index);
    if (it != commanded.end()) latency_ms.push_back(1e3 * (it->second - f.capture_t_s));
    skipped += f.skipped_before;
  }
  for (const StepRecord& s : steps_) {
    if (std::isfinite(s.box_age_ms)) age_ms.push_back(s.box_age_ms);
  }
  nlohmann::ordered_json j;
  j["capture_to_command_ms_p50"] = robot::QuantileJson(latency_ms, 0.5);
  j["capture_to_command_ms_p99"] = robot::QuantileJson(latency_ms, 0.99);
  j["capture_to_command_ms_max"] = robot::QuantileJson(latency_ms, 1.0);
  j["box_age_at_control_ms_p50"] = robot::QuantileJson(age_ms, 0.5);
  j["box_age_at_control_ms_p99"] = robot::QuantileJson(age_ms, 0.99);
  const auto rate = perception_.timing.rate_hz();
  j["perception_rate_hz"] = rate ? nlohmann::json(*rate) : nlohmann::json(nullptr);
  j["frames_captured"] = capture_.timing.cycles();
  j["frames_perceived"] = perceived_.size();
  j["frames_skipped_by_perception"] = skipped;
  j["commands_skipped_by_bus"] = skipped_commands_;
  nlohmann::ordered_json control = control_.Json();
  control["wake_late_ms_p99"] = robot::QuantileJson(wake_late_ms_, 0.99);
  j["control"] = control;
  j["capture"] = capture_.Json();
  j["perception"] = perception_.Json();
  j["bus"] = bus_.Json();
  return j;
}

// A frame of another shape than the robot file's camera would be stretched to it: the pixels
// the controller reads would not be the camera's. Another size of the same shape is scaled.
void CheckInputSize(cv::VideoCapture& camera, const robot::RobotConfig& config) {
  const int w = static_cast<int>(camera.get(cv::CAP_PROP_FRAME_WIDTH));
  const int h = static_cast<int>(camera.get(cv::CAP_PROP_FRAME_HEIGHT));
  const int cw = config.camera.width_px, ch = config.camera.height_px;
  if (w <= 0 || h <= 0 || (w == cw && h == ch)) return;
  const std::string sizes = std::to_string(w) + "x" + std::to_string(h) + " input, " +
                            std::to_string(cw) + "x" + std::to_string(ch) + " camera.width_px x height_px";
  if (std::abs(static_cast<double>(w) * ch - static_cast<double>(h) * cw) > 0.01 * w * ch) {
    throw std::runtime_error("--input: " + sizes + ": another aspect ratio; give a robot file "
                             "(--robot/--set camera.*) for this camera");
  }
  spdlog::warn("--input: {}: every frame is scaled to the camera's size", sizes);
}

// The controller and robot keys, as follow_sim builds them: a variant file's controller and keys
// (errors name the file), then --solver, then --set on top.
struct ControllerChoice {
  std::string name, variant_label;
  std::vector<std::string> overrides;
  robot::OverrideOrigins origins;
};

ControllerChoice ChooseController(const Args& args) {
  ControllerChoice c{args.controller, "", {}, {}};
  if (!args.variant_file.empty()) {
    const apps::Variant variant = apps::ReadVariant(args.variant_file);
    c = {variant.controller, variant.label, variant.overrides, variant.origins};
  }
  if (!args.solver.empty()) {
    if (c.name != "mpc") {
      throw std::invalid_argument("--solver picks the backend of --controller mpc; controller '" +
                                  c.name + "' has none to pick");
    }
    c.overrides.push_back("mpc.solver=" + args.solver);
    c.origins.erase("mpc.solver");
  }
  for (const std::string& o : args.overrides) {
    c.overrides.push_back(o);
    c.origins.erase(o.substr(0, o.find('=')));
  }
  return c;
}

int Run(const Args& args) {
  const ControllerChoice choice = ChooseController(args);
  const robot::RobotConfig config =
      robot::LoadRobotConfig(args.robot, choice.overrides, choice.origins);
  auto controller = robot::MakeController(choice.name, config);
  // The video is staged too; its folder is made now (and taken back if the run fails), so that
  // --video may name a file in the --out folder.
  std::optional<apps::StagedFile> video_file;
  if (!args.video.empty()) video_file.emplace(args.video, "--video");
  cv::VideoCapture camera = OpenCamera(args.input);
  CheckInputSize(camera, config);
  const bool device = args.input.find_first_not_of("0123456789") == std::string::npos;
  perception::TrackPipeline tracker(cv::Size(config.camera.width_px, config.camera.height_px),
                                    perception::ParseTrackerConfig(args.tracker).tracker);
  const std::string port_path = !args.port.empty() ? args.port : config.bus.port;
  if (!args.dry_run && port_path.empty()) {
    throw std::runtime_error("give --port PATH (or bus.port in the robot file) or --dry-run");
  }
  // Every output is written under a temporary name and renamed once the run has ended (also on
  // SIGINT, which ends it cleanly): a run that fails half-way leaves no trace, control.csv,
  // frames.csv, summary.json or video that looks like a result, and takes back a folder it made.
  // Declared before the emulator, so that the emulator's link is gone when the folder is.
  apps::OutputFolder out_folder(args.out_dir);
  std::optional<EmulatorProcess> emulator;
  if (args.dry_run) emulator.emplace(config, fs::path(args.out_dir) / "dxl-bus");
  const std::string port_path_or_link =
      args.dry_run ? (fs::path(args.out_dir) / "dxl-bus").string() : port_path;
  const int baud_bps = args.baud_bps > 0 ? args.baud_bps : config.bus.baud_bps;
  drivers::SerialPort port({port_path_or_link, baud_bps});
  drivers::DxlBus::Options bus_options = config.bus.bus;
  // The emulator is a process on this host: on a loaded one it can answer late, which a real
  // bus never does. The real bus keeps the robot file's bus.latency_s.
  if (args.dry_run) bus_options.timeout_margin_s = std::max(bus_options.timeout_margin_s, 0.2);
  robot::DynamixelRobot motors(config, &port, bus_options);
  // A real head (and the dry run's emulator process) starts wherever it was left: the bring-up
  // checks the servos and brings the head to the configured start pose first.
  Check(motors.Start(0.0, robot::BringUpOptions{port_path_or_link, baud_bps, robot::RealTimeClock(), {}}));
  for (const std::string& line : motors.start_log()) spdlog::info("{}", line);
  std::optional<cv::VideoWriter> video;
  if (!args.video.empty()) {
    const double fps = camera.get(cv::CAP_PROP_FPS);
    video.emplace(video_file->Path().string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                  fps > 0.0 ? fps : config.control_hz,
                  cv::Size(config.camera.width_px, config.camera.height_px));
    if (!video->isOpened()) throw std::runtime_error("--video " + args.video + ": cannot write");
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  // The motors' clock starts again at zero here: the bring-up's times are its own.
  Pipeline pipeline(config, controller.get(), &camera, !device, &tracker, &motors, &video,
                    args.duration_s, out_folder.Stage("control.csv"));
  pipeline.Run();
  if (video) video->release();
  // The bus thread has sent the final stop; every stage thread has ended. The torque policy.
  const double t_end = pipeline.now_s();
  const bool final_stop_sent = pipeline.final_stop_sent();
  if (args.torque_off_on_exit) {
    (void)motors.Read(t_end);  // fresh state for the drivers' stale check
    (void)motors.Release(t_end);
  }
  const robot::ActuationFailures& failures = motors.failures();
  if (!final_stop_sent) {
    spdlog::error("the final stop did not reach the bus ({}); the servos stop by their Bus "
                  "Watchdog only if it is armed: check the robot", failures.last);
  }
  if (failures.commands + failures.torque_changes > 0) {
    spdlog::warn("{} motor command(s) and {} torque change(s) failed; first: {}; last: {}",
                 failures.commands, failures.torque_changes, failures.first, failures.last);
  }
  {
    std::ofstream trace(out_folder.Stage("trace.csv"));
    robot::WriteTraceCsv(pipeline.rows(), trace);
    if (!trace.flush()) throw std::runtime_error("cannot write trace.csv in " + args.out_dir);
  }
  pipeline.WriteFramesCsv(out_folder.Stage("frames.csv"));
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const nlohmann::ordered_json figures = pipeline.Summary();
  nlohmann::ordered_json summary = {
      {"input", args.input}, {"robot", config.robot_source}, {"controller", controller->name()},
      {"variant", choice.variant_label.empty() ? nlohmann::ordered_json(nullptr)
                                               : nlohmann::ordered_json(choice.variant_label)},
      {"variant_file", args.variant_file.empty() ? nlohmann::ordered_json(nullptr)
                                                 : nlohmann::ordered_json(args.variant_file)},
      {"version", apps::VersionText()},  // which build drove the robot
      {"steps", pipeline.rows().size()}, {"control_hz", config.control_hz},
      {"latency_compensation", robot::ToString(config.controller.latency_compensation)},
      {"latency_compensated", robot::CompensatesLatency(config.controller, choice.name)},
      {"stopped_by_signal", g_stop.load()}, {"final_stop_sent", final_stop_sent},
      {"overruns", figures["control"]["overruns"]}, {"dry_run", args.dry_run},
      {"failed_commands", failures.commands}, {"failed_torque_changes", failures.torque_changes}};
  summary.update(figures);
  summary["process_cpu_s"] = usage.ru_utime.tv_sec + 1e-6 * usage.ru_utime.tv_usec +
                             usage.ru_stime.tv_sec + 1e-6 * usage.ru_stime.tv_usec;
  double load[3] = {0, 0, 0};
  if (getloadavg(load, 3) == 3) summary["load_average"] = {load[0], load[1], load[2]};
  out_folder.Write("summary.json", summary.dump(2) + "\n");
  out_folder.Commit();
  if (video_file) video_file->Commit();
  const auto& c = figures["control"];
  std::cout << pipeline.rows().size() << " control steps at " << c["rate_hz"].dump() << " Hz, "
            << c["overruns"].dump() << " overruns, period jitter p99 " << c["jitter_ms_p99"].dump()
            << " ms; perception " << figures["perception_rate_hz"].dump()
            << " Hz; capture to command p50 " << figures["capture_to_command_ms_p50"].dump()
            << " ms, p99 " << figures["capture_to_command_ms_p99"].dump() << " ms; wrote "
            << args.out_dir << "\n";
  return final_stop_sent ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  apps::UseStderrLogger("follow_robot");
  Args args;
  CLI::App app{"Follow a person with the robot: camera, detector, FlowTrack++, controller, "
               "Dynamixel drivers."};
  apps::StandardFlags(app);
  app.add_option("--input", args.input, "camera device number (V4L2) or a video file")->required();
  app.add_option("--robot", args.robot,
                 "robot file (NAME in robot/robots, or a path): camera, joints, base, bus, "
                 "controller settings");
  app.add_option("--controller", args.controller, "servo, mpc, mpc-ipopt or mpc-ceres")
      ->check(CLI::IsMember(robot::ControllerNames()));
  app.add_option("--solver", args.solver,
                 "MPC backend for --controller mpc (sets mpc.solver; default: the robot file's)")
      ->check(CLI::IsMember({"ipopt", "ceres"}));
  app.add_option("--variant", args.variant_file,
                 "controller variant file (controller + set: {...}), e.g. follow_tune's best.yaml; "
                 "replaces --controller, --set still applies on top (default: none)")
      ->check(CLI::ExistingFile);
  app.add_option("--set", args.overrides, "override any robot key, e.g. rates.control_hz=30 (default: none)")
      ->default_str("");
  auto* port = app.add_option("--port", args.port, "serial port of the Dynamixel bus (default: the robot file's bus.port)");
  app.add_option("--baud", args.baud_bps, "baud rate (default: the robot file's bus.baud_bps)")->default_str("");
  app.add_flag("--dry-run", args.dry_run,
               "drive an emulated bus (dxl_bus_emulator on a pty) instead of --port")
      ->excludes(port);
  app.add_option("--duration", args.duration_s, "stop after this many seconds (0: until SIGINT)")
      ->check(apps::SecondsOrZero());
  app.add_option("--video", args.video, "write the camera view with box and tracker state (AVI; default: none)");
  app.add_option("--tracker", args.tracker,
                 "FlowTrack++ configuration, as follow_track's --config (perception/README.md)")
      ->capture_default_str();
  app.add_flag("--torque-off-on-exit", args.torque_off_on_exit,
               "switch torque off after the final stop (default: hold)");
  app.add_option("--out", args.out_dir, "output folder")->required();
  CLI11_PARSE(app, argc, argv);
  return apps::ReportErrors([&] { return Run(args); });
}
