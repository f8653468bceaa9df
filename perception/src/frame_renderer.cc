#include "pantilt/perception/frame_renderer.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pantilt/perception/assets.h"

namespace pantilt::perception {
namespace {

using Vec3 = Eigen::Vector3d;
constexpr double kNearM = 0.05;
constexpr std::uint8_t kSolidId = 255;

// Camera geometry shared by every primitive of one frame.
struct View {
  models::PinholeCamera camera;
  Eigen::Matrix3d world_r_camera;
  Vec3 centre;
  cv::Matx33d k;

  Vec3 ToCamera(const Vec3& p_world) const {
    return world_r_camera.transpose() * (p_world - centre);
  }
  cv::Point2d Project(const Vec3& p_camera) const {
    return {camera.cx_px + camera.fx_px * p_camera.x() / p_camera.z(),
            camera.cy_px + camera.fy_px * p_camera.y() / p_camera.z()};
  }
  // Homography taking plane coordinates (s, t, 1) to pixels for the plane p = origin + s a + t b.
  cv::Matx33d PlaneHomography(const Vec3& origin, const Vec3& a, const Vec3& b) const {
    Eigen::Matrix3d m;
    m.col(0) = world_r_camera.transpose() * a;
    m.col(1) = world_r_camera.transpose() * b;
    m.col(2) = ToCamera(origin);
    cv::Matx33d mc;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) mc(r, c) = m(r, c);
    }
    return k * mc;
  }
};

// Clips a camera-frame polygon to z >= kNearM (Sutherland-Hodgman on one plane).
std::vector<Vec3> ClipNear(const std::vector<Vec3>& poly) {
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Vec3& a = poly[i];
    const Vec3& b = poly[(i + 1) % poly.size()];
    const bool ina = a.z() >= kNearM;
    const bool inb = b.z() >= kNearM;
    if (ina) out.push_back(a);
    if (ina != inb) out.push_back(a + (b - a) * ((kNearM - a.z()) / (b.z() - a.z())));
  }
  return out;
}

// Projected, near-clipped polygon of world points; empty when nothing is in front.
std::vector<cv::Point2d> ProjectPolygon(const View& view, const std::vector<Vec3>& world) {
  std::vector<Vec3> cam;
  cam.reserve(world.size());
  for (const Vec3& p : world) cam.push_back(view.ToCamera(p));
  std::vector<cv::Point2d> out;
  for (const Vec3& p : ClipNear(cam)) out.push_back(view.Project(p));
  return out;
}

cv::Rect RoiOf(const std::vector<cv::Point2d>& poly, const cv::Size& image) {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const cv::Point2d& p : poly) {
    x0 = std::min(x0, p.x);
    y0 = std::min(y0, p.y);
    x1 = std::max(x1, p.x);
    y1 = std::max(y1, p.y);
  }
  x0 = std::clamp(std::floor(x0) - 1, 0.0, static_cast<double>(image.width));
  y0 = std::clamp(std::floor(y0) - 1, 0.0, static_cast<double>(image.height));
  x1 = std::clamp(std::ceil(x1) + 1, 0.0, static_cast<double>(image.width));
  y1 = std::clamp(std::ceil(y1) + 1, 0.0, static_cast<double>(image.height));
  return {static_cast<int>(x0), static_cast<int>(y0), static_cast<int>(x1 - x0),
          static_cast<int>(y1 - y0)};
}

// One frame being drawn: colour, what covers each pixel (0 ground or sky, kSolidId a wall or
// box, 1 + i person i) and the inverse depth 1/z of the nearest wall or box there (0: none).
struct Canvas {
  cv::Mat image;          // CV_8UC3
  cv::Mat ids;            // CV_8U
  cv::Mat inverse_depth;  // CV_32F
};

// 1/z over a plane as an affine function of the pixel coordinates: on the plane n . X = d
// (camera frame) the ray X = z ((u - cx) / fx, (v - cy) / fy, 1) has 1/z = n . ray / d. Planes
// then compare by a few multiply-adds per pixel, which is what makes the depth test cheap.
struct InverseDepth {
  double per_u = 0.0, per_v = 0.0, offset = 0.0;
  // Pixel (x, y) covers [x, x + 1) x [y, y + 1); its centre stands for it.
  float At(int x, int y) const {
    return static_cast<float>(per_u * (x + 0.5) + per_v * (y + 0.5) + offset);
  }
};

// False for a plane through the camera centre: seen edge-on, it covers no area.
bool PlaneInverseDepth(const View& view, const Vec3& point_world, const Vec3& normal_world,
                       InverseDepth* out) {
  const Vec3 n = view.world_r_camera.transpose() * normal_world;
  const double d = n.dot(view.ToCamera(point_world));
  if (std::abs(d) < 1e-12) return false;
  const models::PinholeCamera& c = view.camera;
  out->per_u = n.x() / (c.fx_px * d);
  out->per_v = n.y() / (c.fy_px * d);
  out->offset = (n.z() - n.x() * c.cx_px / c.fx_px - n.y() * c.cy_px / c.fy_px) / d;
  return true;
}

// Paints the masked pixels of `roi` where `plane` is nearer than every solid drawn so far, with
// the colour of `patch` (roi-sized) or, when `patch` is empty, `colour`.
void PaintSolid(const cv::Rect& roi, const cv::Mat& mask, const InverseDepth& plane,
                const cv::Mat& patch, const cv::Scalar& colour, Canvas* canvas) {
  const cv::Vec3b flat(cv::saturate_cast<std::uint8_t>(colour[0]),
                       cv::saturate_cast<std::uint8_t>(colour[1]),
                       cv::saturate_cast<std::uint8_t>(colour[2]));
  for (int y = 0; y < roi.height; ++y) {
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    cv::Vec3b* o = canvas->image.ptr<cv::Vec3b>(roi.y + y) + roi.x;
    std::uint8_t* id = canvas->ids.ptr<std::uint8_t>(roi.y + y) + roi.x;
    float* depth = canvas->inverse_depth.ptr<float>(roi.y + y) + roi.x;
    const cv::Vec3b* p = patch.empty() ? nullptr : patch.ptr<cv::Vec3b>(y);
    for (int x = 0; x < roi.width; ++x) {
      if (m[x] == 0) continue;
      const float inverse = plane.At(roi.x + x, roi.y + y);
      if (!(inverse > depth[x])) continue;
      o[x] = p != nullptr ? p[x] : flat;
      id[x] = kSolidId;
      depth[x] = inverse;
    }
  }
}

void FillPolygon(const std::vector<cv::Point2d>& poly, const cv::Rect& roi, cv::Mat* mask) {
  std::vector<cv::Point> pts;
  pts.reserve(poly.size());
  constexpr int kShift = 4;  // sub-pixel vertices
  for (const cv::Point2d& p : poly) {
    pts.emplace_back(static_cast<int>(std::lround((p.x - roi.x) * (1 << kShift))),
                     static_cast<int>(std::lround((p.y - roi.y) * (1 << kShift))));
  }
  cv::fillConvexPoly(*mask, pts, cv::Scalar(255), cv::LINE_8, kShift);
}

cv::Matx33d Translate(double dx, double dy) { return {1, 0, dx, 0, 1, dy, 0, 0, 1}; }

cv::Mat MakeGroundTexture(cv::RNG& rng) {
  // Grass-and-gravel mottling at a few scales, so the tracker and flow have texture to use.
  cv::Mat tex(512, 512, CV_32FC3, cv::Scalar(70, 110, 95));
  for (int octave = 0; octave < 4; ++octave) {
    const int cells = 8 << octave;
    cv::Mat noise(cells, cells, CV_32FC3);
    rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0),
             cv::Scalar(10, 12, 10) * (1.0 / (1 + octave * 0.5)));
    // Wrapped padding before the resize keeps the texture seamless under BORDER_WRAP.
    const int f = tex.cols / cells;
    cv::Mat padded, up;
    cv::copyMakeBorder(noise, padded, 2, 2, 2, 2, cv::BORDER_WRAP);
    cv::resize(padded, up, padded.size() * f, 0, 0, cv::INTER_CUBIC);
    tex += up(cv::Rect(2 * f, 2 * f, tex.cols, tex.rows));
  }
  for (int i = 0; i < 300; ++i) {
    const cv::Point c(rng.uniform(0, 512), rng.uniform(0, 512));
    const double g = rng.uniform(-25.0, 25.0);
    cv::circle(tex, c, rng.uniform(1, 4), cv::Scalar(70 + g, 100 + g, 100 + g), cv::FILLED);
  }
  cv::Mat out;
  tex.convertTo(out, CV_8UC3);
  return out;
}

cv::Mat MakeWallTexture(cv::RNG& rng) {
  // Bricks 0.24 m x 0.08 m at 0.02 m per pixel, each with its own shade.
  cv::Mat tex(256, 240, CV_8UC3, cv::Scalar(170, 175, 180));
  const int bw = 12, bh = 4;
  for (int r = 0; r * bh < tex.rows; ++r) {
    for (int c = -1; c * bw < tex.cols; ++c) {
      const int x = c * bw + (r % 2) * bw / 2;
      const double g = rng.uniform(-20.0, 20.0);
      cv::rectangle(tex, cv::Rect(x, r * bh, bw - 1, bh - 1),
                    cv::Scalar(60 + g, 80 + g, 150 + 1.5 * g), cv::FILLED);
    }
  }
  return tex;
}

void SkyAndGround(const View& view, const cv::Mat& ground, double m_per_px, cv::Mat* image) {
  // The camera never rolls, so the horizon is a row: rays with no downward component see sky.
  const Eigen::Vector3d down_row = view.world_r_camera.row(2);
  int horizon = 0;
  for (; horizon < image->rows; ++horizon) {
    const double dz =
        down_row.y() * (horizon - view.camera.cy_px) / view.camera.fy_px + down_row.z();
    if (dz < -0.01) break;
    const double t = std::clamp(1.0 - horizon / static_cast<double>(image->rows), 0.0, 1.0);
    image->row(horizon).setTo(cv::Scalar(230 - 40 * t, 200 - 30 * t, 170 - 30 * t));
  }
  if (horizon >= image->rows) return;
  // Ground texture pixel (s, t) is the world point (s, t, 0) * m_per_px.
  const cv::Matx33d h =
      Translate(0, -horizon) *
      view.PlaneHomography(Vec3::Zero(), Vec3(m_per_px, 0, 0), Vec3(0, m_per_px, 0));
  cv::Mat rows = image->rowRange(horizon, image->rows);
  cv::warpPerspective(ground, rows, h, rows.size(), cv::INTER_LINEAR, cv::BORDER_WRAP);
}

void DrawWall(const View& view, const Wall& wall, const cv::Mat& tex, double m_per_px,
              Canvas* canvas) {
  const Vec3 a(wall.x0_m, wall.y0_m, 0.0), b(wall.x1_m, wall.y1_m, 0.0), up(0, 0, wall.height_m);
  const std::vector<cv::Point2d> poly = ProjectPolygon(view, {a, b, b + up, a + up});
  if (poly.size() < 3) return;
  InverseDepth plane;
  if (!PlaneInverseDepth(view, a, (b - a).cross(up), &plane)) return;
  const cv::Rect roi = RoiOf(poly, canvas->image.size());
  if (roi.area() == 0) return;
  const Vec3 along = (b - a).normalized() * m_per_px;
  const cv::Matx33d h =
      Translate(-roi.x, -roi.y) * view.PlaneHomography(a + up, along, Vec3(0, 0, -m_per_px));
  cv::Mat patch, mask = cv::Mat::zeros(roi.size(), CV_8U);
  cv::warpPerspective(tex, patch, h, roi.size(), cv::INTER_LINEAR, cv::BORDER_WRAP);
  FillPolygon(poly, roi, &mask);
  PaintSolid(roi, mask, plane, patch, cv::Scalar(), canvas);
}

void DrawBox(const View& view, const BoxOccluder& box, Canvas* canvas) {
  // The box's own axes: ex along size_x, ey along size_y, turned by yaw about the vertical.
  const Vec3 ex(std::cos(box.yaw_rad), std::sin(box.yaw_rad), 0.0);
  const Vec3 ey(-ex.y(), ex.x(), 0.0);
  const Vec3 hx = 0.5 * box.size_x_m * ex, hy = 0.5 * box.size_y_m * ey;
  const Vec3 z(0, 0, box.height_m);
  const Vec3 c(box.x_m, box.y_m, 0.0);
  struct Face {
    Vec3 normal;
    std::vector<Vec3> corners;
    double shade;
  };
  const std::vector<Face> faces = {
      {ex, {c + hx - hy, c + hx + hy, c + hx + hy + z, c + hx - hy + z}, 0.85},
      {-ex, {c - hx - hy, c - hx + hy, c - hx + hy + z, c - hx - hy + z}, 0.7},
      {ey, {c - hx + hy, c + hx + hy, c + hx + hy + z, c - hx + hy + z}, 0.95},
      {-ey, {c - hx - hy, c + hx - hy, c + hx - hy + z, c - hx - hy + z}, 0.6},
      {Vec3(0, 0, 1), {c - hx - hy + z, c + hx - hy + z, c + hx + hy + z, c - hx + hy + z}, 1.1},
  };
  for (const Face& f : faces) {
    // Only the faces turned towards the camera show (back faces are hidden by the front ones).
    if (f.normal.dot(view.centre - f.corners[0]) <= 0.0) continue;
    const std::vector<cv::Point2d> poly = ProjectPolygon(view, f.corners);
    if (poly.size() < 3) continue;
    InverseDepth plane;
    if (!PlaneInverseDepth(view, f.corners[0], f.normal, &plane)) continue;
    const cv::Rect roi = RoiOf(poly, canvas->image.size());
    if (roi.area() == 0) continue;
    cv::Mat mask = cv::Mat::zeros(roi.size(), CV_8U);
    FillPolygon(poly, roi, &mask);
    PaintSolid(roi, mask, plane, cv::Mat(), box.bgr * f.shade, canvas);
  }
}

double PolygonArea(const std::vector<cv::Point2d>& poly) {
  double a = 0.0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const cv::Point2d& p = poly[i];
    const cv::Point2d& q = poly[(i + 1) % poly.size()];
    a += p.x * q.y - q.x * p.y;
  }
  return 0.5 * std::abs(a);
}

// Draws one person's billboard and fills `truth`; returns the silhouette area the person would
// cover in an unbounded image (0 when not in front of the camera).
double DrawPerson(const View& view, const PersonInstance& p, const cv::Mat& rgba, double fill,
                  std::uint8_t id, Canvas* canvas, PersonTruth* truth) {
  // The billboard faces the camera: its width runs perpendicular to the horizontal line of
  // sight, pointing to the image right. The 1 px sprite margin lies outside the person.
  const Vec3 foot(p.x_m, p.y_m, 0.0);
  Vec3 side(-(foot.y() - view.centre.y()), foot.x() - view.centre.x(), 0.0);
  if (side.norm() < 1e-6) return 0.0;
  side.normalize();
  if (side.dot(view.world_r_camera.col(0)) < 0.0) side = -side;
  const double width_m = p.height_m * (rgba.cols - 2.0) / (rgba.rows - 2.0);
  const Vec3 up(0, 0, p.height_m);
  const std::vector<Vec3> corners = {foot + up - 0.5 * width_m * side,
                                     foot + up + 0.5 * width_m * side, foot + 0.5 * width_m * side,
                                     foot - 0.5 * width_m * side};
  std::vector<cv::Point2f> dst;
  std::vector<cv::Point2d> quad;
  for (const Vec3& c : corners) {
    const Vec3 pc = view.ToCamera(c);
    if (pc.z() < kNearM) return 0.0;
    quad.push_back(view.Project(pc));
    dst.emplace_back(quad.back());
  }
  truth->in_front = true;
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const cv::Point2d& d : quad) {
    x0 = std::min(x0, d.x);
    y0 = std::min(y0, d.y);
    x1 = std::max(x1, d.x);
    y1 = std::max(y1, d.y);
  }
  truth->box_px = cv::Rect2d(x0, y0, x1 - x0, y1 - y0);
  const double area = PolygonArea(quad) * fill;
  const cv::Rect roi = RoiOf(quad, canvas->image.size());
  if (roi.area() == 0) return area;
  InverseDepth plane;
  if (!PlaneInverseDepth(view, foot, side.cross(up), &plane)) return area;
  // Sprite pixel edges 1 .. cols-1 (centres 0.5 .. cols-1.5) span the person.
  const std::vector<cv::Point2f> src = {{0.5f, 0.5f},
                                        {rgba.cols - 1.5f, 0.5f},
                                        {rgba.cols - 1.5f, rgba.rows - 1.5f},
                                        {0.5f, rgba.rows - 1.5f}};
  std::vector<cv::Point2f> dst_roi;
  dst_roi.reserve(dst.size());
  for (const cv::Point2f& d : dst) dst_roi.emplace_back(d.x - roi.x - 0.5f, d.y - roi.y - 0.5f);
  cv::Mat patch;
  cv::warpPerspective(rgba, patch, cv::getPerspectiveTransform(src, dst_roi), roi.size(),
                      cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  // People go far to near over each other (alpha blending needs that order) but are depth-tested
  // against the walls and boxes, so a wide panel hides a person behind it wherever its centre is.
  for (int y = 0; y < roi.height; ++y) {
    const cv::Vec4b* s = patch.ptr<cv::Vec4b>(y);
    cv::Vec3b* o = canvas->image.ptr<cv::Vec3b>(roi.y + y) + roi.x;
    std::uint8_t* m = canvas->ids.ptr<std::uint8_t>(roi.y + y) + roi.x;
    const float* depth = canvas->inverse_depth.ptr<float>(roi.y + y) + roi.x;
    for (int x = 0; x < roi.width; ++x) {
      const int a = s[x][3];
      if (a == 0 || !(plane.At(roi.x + x, roi.y + y) > depth[x])) continue;
      for (int c = 0; c < 3; ++c) {
        o[x][c] = static_cast<std::uint8_t>((s[x][c] * a + o[x][c] * (255 - a) + 127) / 255);
      }
      if (a > 127) m[x] = id;
    }
  }
  return area;
}

}  // namespace

bool FrameRendererOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (!(ground_m_per_px > 0.0)) return fail("ground_m_per_px must be positive");
  if (!(wall_m_per_px > 0.0)) return fail("wall_m_per_px must be positive");
  if (!(noise_sigma >= 0.0)) return fail("noise_sigma must be non-negative");
  return true;
}

FrameRenderer::FrameRenderer(const FrameRendererOptions& options) : options_(options) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument("FrameRendererOptions: " + error);
  cv::RNG rng(options.seed);
  ground_texture_ = MakeGroundTexture(rng);
  wall_texture_ = MakeWallTexture(rng);
  std::vector<std::string> files = options.sprite_files;
  if (files.empty()) {
    for (int i = 1; i <= 6; ++i)
      files.push_back(AssetPath("sprites/person_0" + std::to_string(i) + ".png"));
  }
  for (const std::string& file : files) {
    Sprite s;
    s.rgba = cv::imread(RequireFile(file), cv::IMREAD_UNCHANGED);
    if (s.rgba.empty() || s.rgba.type() != CV_8UC4) {
      throw std::runtime_error("sprite '" + file + "' is not an 8-bit RGBA PNG");
    }
    cv::flip(s.rgba, s.rgba_mirrored, 1);
    cv::Mat alpha;
    cv::extractChannel(s.rgba, alpha, 3);
    s.fill = cv::countNonZero(alpha > 127) / static_cast<double>(alpha.total());
    sprites_.push_back(s);
  }
}

RenderedFrame FrameRenderer::Render(const WorldScene& scene, const models::PinholeCamera& camera,
                                    const models::RigPose<double>& rig, double mount_height_m,
                                    std::uint64_t frame_index) const {
  std::string error;
  if (!camera.IsValid(&error)) throw std::invalid_argument("FrameRenderer: camera: " + error);
  for (const PersonInstance& p : scene.people) {
    if (p.sprite < 0 || p.sprite >= sprite_count()) {
      throw std::invalid_argument("FrameRenderer: person " + std::to_string(p.id) +
                                  " uses unknown sprite " + std::to_string(p.sprite));
    }
    if (!(p.height_m > 0.0)) {
      throw std::invalid_argument("FrameRenderer: person " + std::to_string(p.id) +
                                  " must have a positive height");
    }
  }
  View view;
  view.camera = camera;
  view.world_r_camera = models::WorldFromCameraRotation(rig.theta_rad, rig.alpha_rad, rig.beta_rad);
  view.centre = models::CameraCentreInWorld(rig, mount_height_m);
  view.k = cv::Matx33d(camera.fx_px, 0, camera.cx_px, 0, camera.fy_px, camera.cy_px, 0, 0, 1);

  Canvas canvas;
  canvas.image.create(camera.height_px, camera.width_px, CV_8UC3);
  SkyAndGround(view, ground_texture_, options_.ground_m_per_px, &canvas.image);
  canvas.ids = cv::Mat::zeros(canvas.image.size(), CV_8U);
  canvas.inverse_depth = cv::Mat::zeros(canvas.image.size(), CV_32F);
  for (const Wall& w : scene.walls)
    DrawWall(view, w, wall_texture_, options_.wall_m_per_px, &canvas);
  for (const BoxOccluder& b : scene.occluders) DrawBox(view, b, &canvas);

  // People far to near; the depth test against the solids needs no order.
  std::vector<std::pair<double, std::size_t>> order;
  for (std::size_t i = 0; i < scene.people.size(); ++i) {
    const PersonInstance& p = scene.people[i];
    order.emplace_back(std::hypot(p.x_m - view.centre.x(), p.y_m - view.centre.y()), i);
  }
  std::stable_sort(order.begin(), order.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });

  RenderedFrame frame;
  frame.people.resize(scene.people.size());
  std::vector<double> full_area(scene.people.size(), 0.0);
  for (const auto& item : order) {
    const std::size_t idx = item.second;
    const PersonInstance& p = scene.people[idx];
    const Sprite& sprite = sprites_[static_cast<std::size_t>(p.sprite)];
    frame.people[idx].id = p.id;
    full_area[idx] =
        DrawPerson(view, p, p.mirror ? sprite.rgba_mirrored : sprite.rgba, sprite.fill,
                   static_cast<std::uint8_t>(1 + idx % 250), &canvas, &frame.people[idx]);
  }
  for (std::size_t i = 0; i < frame.people.size(); ++i) {
    if (!(full_area[i] > 0.0)) continue;
    const int visible = cv::countNonZero(canvas.ids == static_cast<int>(1 + i % 250));
    frame.people[i].visible_fraction = std::min(1.0, visible / full_area[i]);
  }
  frame.bgr = canvas.image;
  if (options_.noise_sigma > 0.0) {
    cv::RNG rng(options_.seed * 0x9E3779B97F4A7C15ULL + frame_index);
    cv::Mat noise(frame.bgr.size(), CV_16SC3);
    rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(options_.noise_sigma));
    cv::Mat out;
    cv::add(frame.bgr, noise, out, cv::noArray(), CV_8UC3);
    frame.bgr = out;
  }
  return frame;
}

}  // namespace pantilt::perception
