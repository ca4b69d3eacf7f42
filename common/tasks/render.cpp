#include "tasks/render.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <chrono>
#include <filesystem>
#include <stdexcept>

namespace hipode::tasks {
namespace {

// A surfaceless EGL display with a desktop-OpenGL context current on this thread
// (MuJoCo's renderer needs the compatibility profile).
class EglContext {
 public:
  EglContext() {
    auto get_platform_display =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (!get_platform_display) throw std::runtime_error("EGL: eglGetPlatformDisplayEXT is not available");
    display_ = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    EGLint major = 0, minor = 0;
    if (display_ == EGL_NO_DISPLAY || !eglInitialize(display_, &major, &minor))
      throw std::runtime_error("EGL: cannot initialize the surfaceless display (is libegl-mesa0 installed?)");
    const EGLint config_attributes[] = {EGL_RED_SIZE,   8, EGL_GREEN_SIZE,      8, EGL_BLUE_SIZE, 8,
                                        EGL_ALPHA_SIZE, 8, EGL_DEPTH_SIZE,     24, EGL_STENCIL_SIZE, 8,
                                        EGL_SURFACE_TYPE, EGL_PBUFFER_BIT,  // default is WINDOW_BIT
                                        EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config;
    EGLint count = 0;
    if (!eglChooseConfig(display_, config_attributes, &config, 1, &count) || count < 1)
      throw std::runtime_error("EGL: no RGBA8 / depth 24 / stencil 8 OpenGL config");
    if (!eglBindAPI(EGL_OPENGL_API)) throw std::runtime_error("EGL: cannot bind the OpenGL API");
    context_ = eglCreateContext(display_, config, EGL_NO_CONTEXT, nullptr);
    if (context_ == EGL_NO_CONTEXT) throw std::runtime_error("EGL: cannot create an OpenGL context");
    if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
      throw std::runtime_error("EGL: cannot make the context current without a surface");
  }
  ~EglContext() {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (context_ != EGL_NO_CONTEXT) eglDestroyContext(display_, context_);
    eglTerminate(display_);
  }
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

 private:
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
};

}  // namespace

struct VideoRecorder::Impl {
  std::shared_ptr<const Task> task;
  RenderOptions options;
  EglContext egl;
  // A copy of the model whose offscreen buffer has the requested size (the task's is const).
  std::unique_ptr<mjModel, ModelDeleter> render_model;
  mjvScene scene;
  mjvCamera camera;
  mjvOption option;
  mjrContext context;
  cv::VideoWriter writer;
  std::vector<unsigned char> rgb;  // (height x width x 3), bottom row first
  cv::Mat frame;                   // (height x width) BGR, top row first
  VideoSummary summary;
  double total_ms = 0;
  bool finished = false;

  ~Impl() {
    mjr_freeContext(&context);
    mjv_freeScene(&scene);
  }
};

VideoRecorder::VideoRecorder(std::shared_ptr<const Task> task, const std::string& path, RenderOptions options)
    : impl_(std::make_unique<Impl>()) {
  Impl& i = *impl_;
  i.task = std::move(task);
  i.options = options;
  mjv_defaultScene(&i.scene);
  mjr_defaultContext(&i.context);
  i.render_model.reset(mj_copyModel(nullptr, i.task->model()));
  i.render_model->vis.global.offwidth = options.width;
  i.render_model->vis.global.offheight = options.height;
  const mjModel* m = i.render_model.get();

  mjv_defaultCamera(&i.camera);
  mjv_defaultOption(&i.option);
  const int camera_id = options.camera.empty() ? -1 : mj_name2id(m, mjOBJ_CAMERA, options.camera.c_str());
  if (camera_id >= 0) {
    i.camera.type = mjCAMERA_FIXED;
    i.camera.fixedcamid = camera_id;
  } else {
    i.camera.type = mjCAMERA_TRACKING;
    i.camera.trackbodyid = 1;
    i.camera.distance = 4.0;
    i.camera.elevation = -10;
    i.camera.azimuth = 90;
  }
  mjv_makeScene(m, &i.scene, 1000);
  i.scene.flags[mjRND_SHADOW] = options.shadows;
  i.scene.flags[mjRND_REFLECTION] = 0;
  mjr_makeContext(m, &i.context, mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, &i.context);
  if (i.context.currentBuffer != mjFB_OFFSCREEN) throw std::runtime_error("MuJoCo: no offscreen framebuffer");
  if (i.context.offWidth < options.width || i.context.offHeight < options.height)
    throw std::runtime_error("MuJoCo: offscreen buffer smaller than the requested frame");

  const double fps = options.fps > 0 ? options.fps : 1.0 / i.task->dt();
  const cv::Size size(options.width, options.height);
  std::filesystem::path file(path);
  if (file.extension() == ".mp4" && i.writer.open(file.string(), cv::VideoWriter::fourcc('a', 'v', 'c', '1'), fps, size)) {
    i.summary.codec = "avc1";
  } else {
    if (file.extension() == ".mp4") file.replace_extension(".avi");
    if (!i.writer.open(file.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, size))
      throw std::runtime_error("cv::VideoWriter cannot open '" + file.string() + "' (avc1 and MJPG failed)");
    i.summary.codec = "MJPG";
  }
  i.summary.path = file.string();
  i.rgb.resize(static_cast<std::size_t>(options.width) * options.height * 3);
  i.frame.create(options.height, options.width, CV_8UC3);
}

VideoRecorder::~VideoRecorder() = default;

void VideoRecorder::add_frame(const mjData* d) {
  Impl& i = *impl_;
  if (i.finished) throw std::logic_error("VideoRecorder::add_frame after finish()");
  const auto start = std::chrono::steady_clock::now();
  // mjv_updateScene only reads d; the cast is MuJoCo's signature.
  mjv_updateScene(i.render_model.get(), const_cast<mjData*>(d), &i.option, nullptr, &i.camera, mjCAT_ALL, &i.scene);
  const mjrRect viewport{0, 0, i.options.width, i.options.height};
  mjr_render(viewport, &i.scene, &i.context);
  mjr_readPixels(i.rgb.data(), nullptr, viewport, &i.context);
  // OpenGL rows run bottom-up and RGB; OpenCV wants top-down BGR.
  const cv::Mat rgb(i.options.height, i.options.width, CV_8UC3, i.rgb.data());
  cv::Mat flipped;
  cv::flip(rgb, flipped, 0);
  cv::cvtColor(flipped, i.frame, cv::COLOR_RGB2BGR);
  i.writer.write(i.frame);
  ++i.summary.frames;
  i.total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

VideoSummary VideoRecorder::finish() {
  Impl& i = *impl_;
  if (!i.finished) {
    i.writer.release();
    i.finished = true;
    i.summary.ms_per_frame = i.summary.frames ? i.total_ms / i.summary.frames : 0.0;
  }
  return i.summary;
}

VideoSummary render_random_episode(std::shared_ptr<const Task> task, std::uint64_t seed, std::uint64_t action_seed,
                                   int max_steps, const std::string& path, const RenderOptions& options) {
  Episode episode(task);
  VideoRecorder recorder(task, path, options);
  Rng action_rng(action_seed);
  std::vector<double> action(task->action_dim());
  episode.reset(seed);
  recorder.add_frame(episode.data());
  for (int step = 0; step < max_steps && !episode.done(); ++step) {
    sample_uniform_action(*task, action_rng, action);
    episode.step(std::span<const double>(action));
    recorder.add_frame(episode.data());
  }
  return recorder.finish();
}

VideoSummary render_states(std::shared_ptr<const Task> task, std::span<const double> qpos,
                           std::span<const double> qvel, const std::string& path, const RenderOptions& options) {
  const std::size_t nq = static_cast<std::size_t>(task->nq()), nv = static_cast<std::size_t>(task->nv());
  if (qpos.size() % nq != 0 || qvel.size() % nv != 0 || qpos.size() / nq != qvel.size() / nv)
    throw std::invalid_argument("render_states: qpos has " + std::to_string(qpos.size()) + " values and qvel " +
                                std::to_string(qvel.size()) + "; expected frames x " + std::to_string(nq) +
                                " and frames x " + std::to_string(nv));
  Episode episode(task);
  VideoRecorder recorder(task, path, options);
  for (std::size_t frame = 0; frame < qpos.size() / nq; ++frame) {
    episode.set_state(qpos.subspan(frame * nq, nq), qvel.subspan(frame * nv, nv));
    recorder.add_frame(episode.data());
  }
  return recorder.finish();
}

}  // namespace hipode::tasks
