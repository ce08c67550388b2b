// Over 600 lines: the MJCF builder, the controller, the sensor model and the labeller share the
// model indices and the physical faults' hooks of one MuJoCo model.
#include "pmon/sim/cell.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "pmon/framework/status.h"

namespace pmon::sim {
namespace {

constexpr double kGravity = 9.81;
// A MuJoCo contact counts for the labels when its distance is below this (m): touching within
// 0.1 mm; deeper is penetration under load.
constexpr double kLabelDistM = 1.0e-4;
// Contacts are reported up to this distance (margin) but exert force only below margin − gap = 0.
constexpr double kContactMarginM = 1.0e-4;
// The soft contact's time constant must stay above two physics steps for stability.
constexpr double kMinTimeconstSteps = 2.0;
// An unknown contact set that lasts this long is reported by unknown_steps() (the caller decides).
constexpr double kPi = 3.14159265358979323846;

double Wrap(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}

struct Rect {
  double x0, y0, x1, y1;
};

// A convex piece that is an axis-aligned rectangle, or an error naming it.
absl::StatusOr<Rect> PieceRect(const pmon::v1::Body& b, int piece) {
  std::vector<Vec2> pts;
  for (const auto& name : b.convex_pieces(piece).vertices()) {
    for (const auto& v : b.vertices()) {
      if (v.name() == name) pts.push_back({v.p().x(), v.p().y()});
    }
  }
  if (pts.size() != 4) {
    return InvalidField(b.name() + ".convex_pieces[" + std::to_string(piece) + "].vertices",
                        pts.size(), "4 vertices of an axis-aligned rectangle (MuJoCo box)");
  }
  Rect r{1e9, 1e9, -1e9, -1e9};
  for (const auto& p : pts) {
    r.x0 = std::min(r.x0, p.x);
    r.y0 = std::min(r.y0, p.y);
    r.x1 = std::max(r.x1, p.x);
    r.y1 = std::max(r.y1, p.y);
  }
  constexpr double kTol = 1e-9;
  for (const auto& p : pts) {
    const bool on_x = std::abs(p.x - r.x0) < kTol || std::abs(p.x - r.x1) < kTol;
    const bool on_y = std::abs(p.y - r.y0) < kTol || std::abs(p.y - r.y1) < kTol;
    if (!on_x || !on_y || r.x1 - r.x0 < 1e-6 || r.y1 - r.y0 < 1e-6) {
      return InvalidField(b.name() + ".convex_pieces[" + std::to_string(piece) + "]",
                          "not an axis-aligned rectangle",
                          "pieces must be axis-aligned rectangles (MuJoCo boxes)");
    }
  }
  return r;
}

std::string BoxXml(const Rect& r, double half_z, const char* name, int contype, int conaffinity) {
  std::ostringstream os;
  os.precision(9);
  os << "<geom name=\"" << name << "\" type=\"box\" pos=\"" << (r.x0 + r.x1) / 2 << " "
     << (r.y0 + r.y1) / 2 << " 0\" size=\"" << (r.x1 - r.x0) / 2 << " " << (r.y1 - r.y0) / 2 << " "
     << half_z << "\" contype=\"" << contype << "\" conaffinity=\"" << conaffinity
     << "\" condim=\"3\" margin=\"" << kContactMarginM << "\" gap=\"" << kContactMarginM
     << "\"/>\n";
  return os.str();
}

bool Solve3(const double a[3][3], const double b[3], double x[3]) {
  const double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                     a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                     a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  if (std::abs(det) < 1e-12) return false;
  for (int c = 0; c < 3; ++c) {
    double m[3][3];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) m[i][j] = (j == c) ? b[i] : a[i][j];
    x[c] = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
            m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
            m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])) /
           det;
  }
  return true;
}

}  // namespace

Cell::Cell(const TaskModel& task, const CellOptions& options) : task_(task), options_(options) {}

Cell::~Cell() {
  if (d_) mj_deleteData(d_);
  if (m_) mj_deleteModel(m_);
}

absl::StatusOr<std::unique_ptr<Cell>> Cell::Create(const TaskModel& task,
                                                   const pmon::v1::ScenarioParameters& params,
                                                   const CellOptions& options) {
  if (!(options.physics_hz >= 2000.0)) {
    return InvalidField("CellOptions.physics_hz", options.physics_hz, ">= 2000");
  }
  const double ratio = options.physics_hz / options.sensor_hz;
  if (!(options.sensor_hz > 0) || std::abs(ratio - std::round(ratio)) > 1e-9) {
    return InvalidField("CellOptions.sensor_hz", options.sensor_hz,
                        "> 0 and dividing physics_hz into whole steps");
  }
  std::unique_ptr<Cell> cell(new Cell(task, options));
  cell->steps_per_sample_ = static_cast<int>(std::lround(ratio));
  PMON_ASSIGN_OR_RETURN(cell->mapper_, ContactMapper::FromTask(task));
  PMON_RETURN_IF_ERROR(cell->Build());
  PMON_RETURN_IF_ERROR(
      cell->Reset({task.proto().initial_pose().x(), task.proto().initial_pose().y(),
                   task.proto().initial_pose().theta()},
                  params));
  return cell;
}

absl::Status Cell::Build() {
  const auto& t = task_.proto();
  const auto& a = options_.arm;
  const auto& w = options_.wrist;
  const auto& wp = t.workpiece();
  if (wp.mass_kg() <= 0) return InvalidField("workpiece.mass_kg", wp.mass_kg(), "> 0");
  if (wp.thickness_m() <= 0) return InvalidField("workpiece.thickness_m", wp.thickness_m(), "> 0");
  if (wp.convex_pieces_size() == 0) {
    return InvalidField("workpiece.convex_pieces", 0, "at least one piece (the collision shape)");
  }
  std::ostringstream x;
  x.precision(9);
  x << "<mujoco model=\"pmon_cell\">\n"
    << "<compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n"
    << "<option timestep=\"" << 1.0 / options_.physics_hz << "\" gravity=\"0 " << -kGravity
    << " 0\" cone=\"pyramidal\" iterations=\"30\" tolerance=\"1e-10\"/>\n"
    << "<size nconmax=\"200\" njmax=\"600\"/>\n"
    << "<default><geom friction=\"" << t.friction() << " 0.005 0.0001\" solref=\""
    << options_.contact_timeconst_s << " " << options_.contact_dampratio
    << "\" solimp=\"0.95 0.99 0.0005\"/></default>\n<worldbody>\n";
  int gi = 0;
  for (int f = 0; f < t.fixture_size(); ++f) {
    const auto& b = t.fixture(f);
    if (b.thickness_m() <= 0) {
      return InvalidField("fixture[" + std::to_string(f) + "].thickness_m", b.thickness_m(), "> 0");
    }
    if (b.convex_pieces_size() == 0) {
      return InvalidField("fixture[" + std::to_string(f) + "].convex_pieces", 0, "at least one");
    }
    for (int p = 0; p < b.convex_pieces_size(); ++p) {
      PMON_ASSIGN_OR_RETURN(Rect r, PieceRect(b, p));
      x << BoxXml(r, b.thickness_m() / 2, ("fix" + std::to_string(gi++)).c_str(), 2, 1);
    }
  }
  if (options_.fault == PhysicalFault::kCollision) {
    // Not in the task file: the labeller maps only fixture (world body) contacts. Parked out of
    // reach; collides with the workpiece only (as the fixture does).
    x << "<body name=\"obstacle\" mocap=\"true\" pos=\"10 10 0\"><geom name=\"obstacle\" "
      << "type=\"box\" size=\"" << kObstacleHalfSideM << " " << kObstacleHalfSideM
      << " 0.05\" contype=\"2\" conaffinity=\"1\" condim=\"3\" margin=\"" << kContactMarginM
      << "\" gap=\"" << kContactMarginM << "\"/></body>\n";
  }
  auto link = [&](double len, double mass) {
    std::ostringstream os;
    os.precision(9);
    const double i = std::max(mass * len * len / 12.0, 1e-5);
    os << "<inertial pos=\"" << len / 2 << " 0 0\" mass=\"" << mass << "\" diaginertia=\"" << i / 10
       << " " << i << " " << i << "\"/>\n";
    return os.str();
  };
  const double gx = wp.grasp().x(), gy = wp.grasp().y();
  const double grip_to_grasp = a.tool_m - a.flange_m;
  // Workpiece body frame in the gripper frame: rotated +90° (tool x axis = workpiece −y), grasp
  // point on the tool axis at the tool tip.
  const double ox = grip_to_grasp + gy, oy = -gx;
  // Inertia of the workpiece: its bounding box.
  double bx0 = 1e9, by0 = 1e9, bx1 = -1e9, by1 = -1e9;
  for (const auto& v : wp.vertices()) {
    bx0 = std::min(bx0, v.p().x());
    by0 = std::min(by0, v.p().y());
    bx1 = std::max(bx1, v.p().x());
    by1 = std::max(by1, v.p().y());
  }
  const double iw = wp.mass_kg() * ((bx1 - bx0) * (bx1 - bx0) + (by1 - by0) * (by1 - by0)) / 12;
  x << "<body name=\"upper_arm\" pos=\"" << a.base.x << " " << a.base.y << " 0\">\n"
    << "<joint name=\"shoulder\" type=\"hinge\" axis=\"0 0 1\" damping=\"" << a.joint_damping
    << "\" armature=\"" << a.armature << "\"/>\n"
    << link(a.upper_arm_m, a.upper_arm_kg) << "<body name=\"forearm\" pos=\"" << a.upper_arm_m
    << " 0 0\">\n<joint name=\"elbow\" type=\"hinge\" axis=\"0 0 1\" damping=\"" << a.joint_damping
    << "\" armature=\"" << a.armature << "\"/>\n"
    << link(a.forearm_m, a.forearm_kg) << "<body name=\"wrist\" pos=\"" << a.forearm_m
    << " 0 0\">\n<joint name=\"wrist_pitch\" type=\"hinge\" axis=\"0 0 1\" damping=\""
    << a.joint_damping / 3 << "\" armature=\"" << a.armature / 4 << "\"/>\n"
    << link(a.flange_m, a.wrist_kg) << "<body name=\"gripper\" pos=\"" << a.flange_m << " 0 0\">\n"
    << "<joint name=\"comp_x\" type=\"slide\" axis=\"1 0 0\" stiffness=\"" << w.k_lin
    << "\" damping=\"" << w.c_lin << "\"/>\n"
    << "<joint name=\"comp_y\" type=\"slide\" axis=\"0 1 0\" stiffness=\"" << w.k_lin
    << "\" damping=\"" << w.c_lin << "\"/>\n"
    << "<joint name=\"comp_r\" type=\"hinge\" axis=\"0 0 1\" stiffness=\"" << w.k_rot
    << "\" damping=\"" << w.c_rot << "\"/>\n"
    << "<inertial pos=\"" << grip_to_grasp / 2 << " 0 0\" mass=\"" << a.gripper_kg
    << "\" diaginertia=\"2e-4 2e-4 2e-4\"/>\n"
    << "<site name=\"ft\" pos=\"0 0 0\"/>\n"
    << "<body name=\"workpiece\" pos=\"" << ox << " " << oy
    << " 0\" quat=\"0.70710678118654757 0 0 0.70710678118654757\">\n"
    << "<inertial pos=\"" << (bx0 + bx1) / 2 << " " << (by0 + by1) / 2 << " 0\" mass=\""
    << wp.mass_kg() << "\" diaginertia=\"" << iw << " " << iw << " " << iw << "\"/>\n";
  if (options_.fault == PhysicalFault::kSlip) {
    // Held by friction only (physical_fault.h): the tool axis is the workpiece's y axis here.
    x << "<joint name=\"slip_axial\" type=\"slide\" axis=\"0 1 0\" limited=\"true\" range=\""
      << -kSlipRangeM << " " << kSlipRangeM << "\" damping=\"2\" frictionloss=\"" << kDefaultSlipForce
      << "\"/>\n<joint name=\"slip_turn\" type=\"hinge\" axis=\"0 0 1\" pos=\"" << gx << " " << gy
      << " 0\" limited=\"true\" range=\"" << -kSlipRangeRad << " " << kSlipRangeRad
      << "\" damping=\"0.002\" frictionloss=\"" << kDefaultSlipTorque << "\"/>\n";
  }
  for (int p = 0; p < wp.convex_pieces_size(); ++p) {
    PMON_ASSIGN_OR_RETURN(Rect r, PieceRect(wp, p));
    x << BoxXml(r, wp.thickness_m() / 2, ("wp" + std::to_string(p)).c_str(), 1, 2);
  }
  x << "</body>\n</body>\n</body>\n</body>\n</body>\n</worldbody>\n"
    << "<sensor><force name=\"ft_force\" site=\"ft\"/><torque name=\"ft_torque\" site=\"ft\"/>"
    << "</sensor>\n</mujoco>\n";
  const std::string xml = x.str();

  mjVFS vfs;
  mj_defaultVFS(&vfs);
  const char* fname = "pmon_cell.xml";
  if (mj_makeEmptyFileVFS(&vfs, fname, static_cast<int>(xml.size())) != 0) {
    return absl::InternalError("MuJoCo VFS: cannot make the model file");
  }
  const int fi = mj_findFileVFS(&vfs, fname);
  std::memcpy(vfs.filedata[fi], xml.data(), xml.size());
  char err[1000] = "";
  m_ = mj_loadXML(fname, &vfs, err, sizeof(err));
  mj_deleteVFS(&vfs);
  if (!m_) return absl::InternalError(std::string("MuJoCo could not load the cell model: ") + err);
  d_ = mj_makeData(m_);

  const char* jn[3] = {"shoulder", "elbow", "wrist_pitch"};
  for (int i = 0; i < 3; ++i) {
    const int j = mj_name2id(m_, mjOBJ_JOINT, jn[i]);
    jnt_q_[i] = m_->jnt_qposadr[j];
    dof_q_[i] = m_->jnt_dofadr[j];
  }
  site_ = mj_name2id(m_, mjOBJ_SITE, "ft");
  wp_body_ = mj_name2id(m_, mjOBJ_BODY, "workpiece");
  grip_body_ = mj_name2id(m_, mjOBJ_BODY, "gripper");
  sens_force_adr_ = m_->sensor_adr[mj_name2id(m_, mjOBJ_SENSOR, "ft_force")];
  sens_torque_adr_ = m_->sensor_adr[mj_name2id(m_, mjOBJ_SENSOR, "ft_torque")];
  for (int g = 0; g < m_->ngeom; ++g) {
    if (m_->geom_bodyid[g] == wp_body_) {
      wp_geoms_.push_back(g);
    } else if (m_->geom_bodyid[g] == 0) {
      fix_geoms_.push_back(g);
    }
  }
  tool_mass_ = m_->body_subtreemass[grip_body_];
  for (int i = 0; i < 3; ++i) wp_pos0_[i] = m_->body_pos[3 * wp_body_ + i];
  for (int i = 0; i < 4; ++i) wp_quat0_[i] = m_->body_quat[4 * wp_body_ + i];
  if (options_.fault == PhysicalFault::kSlip) {
    slip_dof_[0] = m_->jnt_dofadr[mj_name2id(m_, mjOBJ_JOINT, "slip_axial")];
    slip_dof_[1] = m_->jnt_dofadr[mj_name2id(m_, mjOBJ_JOINT, "slip_turn")];
  }
  if (options_.fault == PhysicalFault::kCollision) {
    obstacle_body_ = mj_name2id(m_, mjOBJ_BODY, "obstacle");
    obstacle_mocap_ = m_->body_mocapid[obstacle_body_];
  }
  return absl::OkStatus();
}

std::array<double, 3> Cell::GraspFk(const std::array<double, 3>& q) const {
  const auto& a = options_.arm;
  const double p1 = q[0], p2 = q[0] + q[1], p3 = q[0] + q[1] + q[2];
  return {a.base.x + a.upper_arm_m * std::cos(p1) + a.forearm_m * std::cos(p2) +
              a.tool_m * std::cos(p3),
          a.base.y + a.upper_arm_m * std::sin(p1) + a.forearm_m * std::sin(p2) +
              a.tool_m * std::sin(p3),
          p3};
}

bool Cell::Ik(const Pose& pose, std::array<double, 3>* q) const {
  const auto& a = options_.arm;
  const auto& g = task_.proto().workpiece().grasp();
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  const double gx = pose.x + c * g.x() - s * g.y(), gy = pose.y + s * g.x() + c * g.y();
  const double phi = pose.theta - kPi / 2;
  const double wx = gx - a.tool_m * std::cos(phi) - a.base.x;
  const double wy = gy - a.tool_m * std::sin(phi) - a.base.y;
  const double D = (wx * wx + wy * wy - a.upper_arm_m * a.upper_arm_m - a.forearm_m * a.forearm_m) /
                   (2 * a.upper_arm_m * a.forearm_m);
  if (!(std::abs(D) <= 1.0)) return false;
  const double q2 = -std::acos(D);  // elbow up
  const double q1 = std::atan2(wy, wx) - std::atan2(a.forearm_m * std::sin(q2),
                                                    a.upper_arm_m + a.forearm_m * std::cos(q2));
  const double q3 = Wrap(phi - q1 - q2);
  *q = {Wrap(q1), q2, q3};
  for (int i = 0; i < 3; ++i) {
    if ((*q)[i] < a.q_min[i] || (*q)[i] > a.q_max[i]) return false;
  }
  return true;
}

bool Cell::InWorkspace(const Pose& pose) const {
  std::array<double, 3> q;
  return std::isfinite(pose.x) && std::isfinite(pose.y) && std::isfinite(pose.theta) &&
         Ik(pose, &q);
}

absl::Status Cell::Home() {
  const auto& p = task_.proto().initial_pose();
  return Reset({p.x(), p.y(), p.theta()}, params_);
}

absl::Status Cell::Reset(const Pose& pose, const pmon::v1::ScenarioParameters& params) {
  std::array<double, 3> q;
  if (!Ik(pose, &q)) {
    std::ostringstream os;
    os << "workpiece pose (" << pose.x << ", " << pose.y << ", " << pose.theta
       << ") is outside the arm's workspace (reach or joint limits)";
    return absl::OutOfRangeError(os.str());
  }
  const double friction = params.friction() > 0 ? params.friction() : task_.proto().friction();
  if (!(friction > 0 && friction < 2))
    return InvalidField("scenario.friction", friction, "in (0, 2)");
  const double stiff = params.stiffness_scale() > 0 ? params.stiffness_scale() : 1.0;
  if (!(stiff < 100)) return InvalidField("scenario.stiffness_scale", stiff, "in (0, 100)");
  if (params.noise_scale() < 0 || !std::isfinite(params.noise_scale())) {
    return InvalidField("scenario.noise_scale", params.noise_scale(), ">= 0");
  }
  params_ = params;
  const double tc = std::max(options_.contact_timeconst_s / std::sqrt(stiff),
                             kMinTimeconstSteps / options_.physics_hz);
  for (int g : wp_geoms_) {
    m_->geom_friction[3 * g] = friction;
    m_->geom_solref[2 * g] = tc;
  }
  auto extra = [&](const char* key, double dflt) {
    const auto it = params.extra().find(key);
    return it == params.extra().end() ? dflt : it->second;
  };
  const double fix_friction = options_.fault == PhysicalFault::kJam
                                  ? extra(kJamFriction, kDefaultJamFriction)
                                  : friction;
  if (!(fix_friction > 0 && fix_friction < 2))
    return InvalidField(std::string("scenario.extra.") + kJamFriction, fix_friction, "in (0, 2)");
  for (int g : fix_geoms_) {
    m_->geom_friction[3 * g] = fix_friction;
    m_->geom_solref[2 * g] = tc;
  }
  // Misgrasp: the part's placement in the gripper, rotated about the grasp point and shifted
  // along the tool axis (the gripper's x), from the nominal placement each Reset. Other cells'
  // models are never touched (bit-identical to a build without faults).
  double ang = 0, off = 0;
  if (options_.fault == PhysicalFault::kMisgrasp) {
    ang = extra(kMisgraspAngle, kDefaultMisgraspAngle);
    off = extra(kMisgraspOffset, kDefaultMisgraspOffset);
    if (!(std::abs(ang) < 0.5))
      return InvalidField(std::string("scenario.extra.") + kMisgraspAngle, ang, "|·| < 0.5 rad");
    if (!(std::abs(off) < 0.02))
      return InvalidField(std::string("scenario.extra.") + kMisgraspOffset, off, "|·| < 0.02 m");
  }
  if (options_.fault == PhysicalFault::kMisgrasp) {
    // The grasp point sits at (grip_to_grasp, 0) in the gripper frame; rotating the body about it
    // by ang moves the body origin by R(ang)·(origin − grasp) − (origin − grasp).
    const double gtg = options_.arm.tool_m - options_.arm.flange_m;
    const double rx = wp_pos0_[0] - gtg, ry = wp_pos0_[1];
    const double c = std::cos(ang), sn = std::sin(ang);
    m_->body_pos[3 * wp_body_] = gtg + c * rx - sn * ry + off;
    m_->body_pos[3 * wp_body_ + 1] = sn * rx + c * ry;
    const double hc = std::cos(ang / 2), hs = std::sin(ang / 2);  // q_ang ⊗ q0 (both about z)
    m_->body_quat[4 * wp_body_] = hc * wp_quat0_[0] - hs * wp_quat0_[3];
    m_->body_quat[4 * wp_body_ + 3] = hs * wp_quat0_[0] + hc * wp_quat0_[3];
  }
  if (options_.fault == PhysicalFault::kSlip) {
    const double f = extra(kSlipForce, kDefaultSlipForce), t = extra(kSlipTorque, kDefaultSlipTorque);
    if (!(f > 0)) return InvalidField(std::string("scenario.extra.") + kSlipForce, f, "> 0");
    if (!(t > 0)) return InvalidField(std::string("scenario.extra.") + kSlipTorque, t, "> 0");
    m_->dof_frictionloss[slip_dof_[0]] = f;
    m_->dof_frictionloss[slip_dof_[1]] = t;
  }
  rng_.seed(params.seed());
  gauss_.reset();  // the distribution caches a value: reseeding alone is not a reset
  mj_resetData(m_, d_);
  for (int i = 0; i < 3; ++i) d_->qpos[jnt_q_[i]] = q[i];
  mj_forward(m_, d_);
  x_des_ = GraspFk(q);
  for (int i = 0; i < 3; ++i) {
    const double ki = options_.arm.ki[i];
    integ_[i] = d_->qfrc_bias[dof_q_[i]] / ki;  // the PI integrators hold the arm's weight
  }
  cmd_ = {};
  wrench_filt_ = {};
  accum_ = {};
  accum_n_ = 0;
  steps_ = 0;
  sample_count_ = 0;
  faults_ = {};
  tare_ = GravityWrench();
  const auto& sp = options_.sensor;
  for (int i = 0; i < 3; ++i) bias_[i] = sp.bias_force_n * gauss_(rng_);
  for (int i = 3; i < 6; ++i) bias_[i] = sp.bias_torque_nm * gauss_(rng_);
  for (int i = 0; i < 3; ++i) ripple_phase_[i] = 2 * kPi * (0.5 + 0.5 * std::erf(gauss_(rng_)));
  drift_ = {};
  if (sp.bias_drift_n_per_s > 0) {  // drawn only when on: nominal datasets keep their streams
    const double age = kMaxTareAgeS * std::uniform_real_distribution<double>(0, 1)(rng_);
    for (int i = 0; i < 6; ++i) {
      const double unit = i < 3 ? 1.0 : sp.bias_torque_nm / sp.bias_force_n;
      drift_[i] = unit * sp.bias_drift_n_per_s * gauss_(rng_);
      bias_[i] += drift_[i] * age;
    }
  }
  sample_ = Sample{};
  obstacle_contact_ = false;
  // Labeller starts in the state at this pose.
  event_.reset();
  cand_state_ = -2;
  left_at_ = -1;
  unknown_run_ = 0;
  LabelStep();
  label_state_ = raw_state_;
  cand_state_ = -2;
  left_at_ = -1;
  wrench_phys_ = {};
  return absl::OkStatus();
}

absl::Status Cell::PlaceObstacle(const Vec2& center) {
  if (obstacle_mocap_ < 0) {
    return absl::FailedPreconditionError("PlaceObstacle: the cell was not built with the collision "
                                         "fault (CellOptions.fault)");
  }
  if (!std::isfinite(center.x) || !std::isfinite(center.y))
    return InvalidField("obstacle centre", center.x, "finite");
  d_->mocap_pos[3 * obstacle_mocap_] = center.x;
  d_->mocap_pos[3 * obstacle_mocap_ + 1] = center.y;
  d_->mocap_pos[3 * obstacle_mocap_ + 2] = 0.0;
  return absl::OkStatus();
}

absl::Status Cell::SetCartesianVelocity(const Twist& v) {
  if (!std::isfinite(v.vx)) return InvalidField("velocity.vx", v.vx, "finite");
  if (!std::isfinite(v.vy)) return InvalidField("velocity.vy", v.vy, "finite");
  if (!std::isfinite(v.wz)) return InvalidField("velocity.wz", v.wz, "finite");
  const double sp = std::hypot(v.vx, v.vy);
  if (sp > options_.control.max_speed) {
    return InvalidField("velocity |(vx, vy)|", sp,
                        "<= " + std::to_string(options_.control.max_speed) + " m/s");
  }
  if (std::abs(v.wz) > options_.control.max_rate) {
    return InvalidField("velocity.wz", v.wz,
                        "|wz| <= " + std::to_string(options_.control.max_rate) + " rad/s");
  }
  cmd_ = v;
  return absl::OkStatus();
}

double Cell::time_s() const { return steps_ / options_.physics_hz; }

std::array<double, 3> Cell::joint_positions() const {
  return {d_->qpos[jnt_q_[0]], d_->qpos[jnt_q_[1]], d_->qpos[jnt_q_[2]]};
}
std::array<double, 3> Cell::joint_velocities() const {
  return {d_->qvel[dof_q_[0]], d_->qvel[dof_q_[1]], d_->qvel[dof_q_[2]]};
}

Pose Cell::workpiece_pose() const {
  const double* p = d_->xpos + 3 * wp_body_;
  const double* r = d_->xmat + 9 * wp_body_;
  return {p[0], p[1], std::atan2(r[3], r[0])};
}

std::array<double, 6> Cell::RawWrenchTask() const {
  // MuJoCo's force/torque sensors: the interaction force of the parent (flange) on the gripper
  // subtree, in the site frame. The sensor reports the force the environment exerts on the tool,
  // i.e. the negative, rotated into the task frame.
  const double* R = d_->site_xmat + 9 * site_;
  const double* f = d_->sensordata + sens_force_adr_;
  const double* t = d_->sensordata + sens_torque_adr_;
  std::array<double, 6> w;
  for (int i = 0; i < 3; ++i) {
    w[i] = -(R[3 * i] * f[0] + R[3 * i + 1] * f[1] + R[3 * i + 2] * f[2]);
    w[3 + i] = -(R[3 * i] * t[0] + R[3 * i + 1] * t[1] + R[3 * i + 2] * t[2]);
  }
  return w;
}

std::array<double, 6> Cell::GravityWrench() const {
  const double* com = d_->subtree_com + 3 * grip_body_;
  const double* s = d_->site_xpos + 3 * site_;
  const double fy = -tool_mass_ * kGravity;
  std::array<double, 6> w{};
  w[kFy] = fy;
  // M = r × F with r = com − site, F = (0, fy, 0).
  const double rx = com[0] - s[0], rz = com[2] - s[2];
  w[kTx] = -rz * fy;
  w[kTz] = rx * fy;
  return w;
}

void Cell::ControlStep() {
  const auto& a = options_.arm;
  const auto& c = options_.control;
  const double dt = 1.0 / options_.physics_hz;
  const std::array<double, 3> q = joint_positions();
  const std::array<double, 3> qd = joint_velocities();
  const std::array<double, 3> xk = GraspFk(q);
  double v[3] = {cmd_.vx + c.accommodation * wrench_filt_[0],
                 cmd_.vy + c.accommodation * wrench_filt_[1],
                 cmd_.wz + c.accommodation_rot * wrench_filt_[2]};
  const double sp = std::hypot(v[0], v[1]);
  if (sp > c.max_speed) {
    v[0] *= c.max_speed / sp;
    v[1] *= c.max_speed / sp;
  }
  v[2] = std::clamp(v[2], -c.max_rate, c.max_rate);
  for (int i = 0; i < 3; ++i) x_des_[i] += v[i] * dt;
  const double e[3] = {x_des_[0] - xk[0], x_des_[1] - xk[1], Wrap(x_des_[2] - xk[2])};
  const double p1 = q[0], p2 = q[0] + q[1], p3 = q[0] + q[1] + q[2];
  const double s1 = std::sin(p1), s2 = std::sin(p2), s3 = std::sin(p3);
  const double c1 = std::cos(p1), c2 = std::cos(p2), c3 = std::cos(p3);
  const double J[3][3] = {{-a.upper_arm_m * s1 - a.forearm_m * s2 - a.tool_m * s3,
                           -a.forearm_m * s2 - a.tool_m * s3, -a.tool_m * s3},
                          {a.upper_arm_m * c1 + a.forearm_m * c2 + a.tool_m * c3,
                           a.forearm_m * c2 + a.tool_m * c3, a.tool_m * c3},
                          {1, 1, 1}};
  const double rhs[3] = {v[0] + c.clik_gain * e[0], v[1] + c.clik_gain * e[1],
                         v[2] + c.clik_gain * e[2]};
  double qd_des[3] = {0, 0, 0};
  if (!Solve3(J, rhs, qd_des)) qd_des[0] = qd_des[1] = qd_des[2] = 0;  // singular: hold
  for (int i = 0; i < 3; ++i) {
    const double err = qd_des[i] - qd[i];
    double tau = a.kp[i] * err + a.ki[i] * (integ_[i] + err * dt);
    if (std::abs(tau) < a.torque_limit[i]) {
      integ_[i] += err * dt;  // anti-windup: integrate only while unsaturated
    }
    tau = std::clamp(tau, -a.torque_limit[i], a.torque_limit[i]);
    tau += a.ripple_nm[i] * std::sin(a.ripple_periods * a.gear_ratio[i] * q[i] + ripple_phase_[i]);
    d_->qfrc_applied[dof_q_[i]] = tau;
  }
}

void Cell::SenseStep() {
  const std::array<double, 6> raw = RawWrenchTask();
  const std::array<double, 6> grav = GravityWrench();
  for (int i = 0; i < 6; ++i) accum_[i] += raw[i];
  ++accum_n_;
  // The controller's wrench: gravity-compensated, moment moved to the grasp point, low-passed.
  const double* s = d_->site_xpos + 3 * site_;
  const auto& g = task_.proto().workpiece().grasp();
  const Pose wp = workpiece_pose();
  const double cw = std::cos(wp.theta), sw = std::sin(wp.theta);
  const double gx = wp.x + cw * g.x() - sw * g.y(), gy = wp.y + sw * g.x() + cw * g.y();
  const double fx = raw[kFx] - grav[kFx], fy = raw[kFy] - grav[kFy];
  const double mz = raw[kTz] - grav[kTz];
  wrench_phys_ = {fx, fy, mz};
  const double mz_grasp = mz + (s[0] - gx) * fy - (s[1] - gy) * fx;
  const double dt = 1.0 / options_.physics_hz;
  const double tau = 1.0 / (2 * kPi * options_.control.wrench_filter_hz);
  const double al = dt / (tau + dt);
  wrench_filt_[0] += al * (fx - wrench_filt_[0]);
  wrench_filt_[1] += al * (fy - wrench_filt_[1]);
  wrench_filt_[2] += al * (mz_grasp - wrench_filt_[2]);
}

void Cell::LabelStep() {
  points_.clear();
  obstacle_contact_ = false;
  for (int i = 0; i < d_->ncon; ++i) {
    const mjContact& c = d_->contact[i];
    if (c.dist > kLabelDistM) continue;
    const bool w1 = m_->geom_bodyid[c.geom1] == wp_body_, w2 = m_->geom_bodyid[c.geom2] == wp_body_;
    if (obstacle_body_ >= 0 && (w1 || w2) &&
        (m_->geom_bodyid[c.geom1] == obstacle_body_ || m_->geom_bodyid[c.geom2] == obstacle_body_))
      obstacle_contact_ = true;
    const bool f1 = m_->geom_bodyid[c.geom1] == 0, f2 = m_->geom_bodyid[c.geom2] == 0;
    if ((w1 && f2) || (w2 && f1)) points_.push_back({c.pos[0], c.pos[1]});
  }
  if (points_.empty()) {
    raw_keys_.clear();
  } else {
    raw_keys_ = mapper_.Map(points_, workpiece_pose());
  }
  raw_state_ = task_.StateWithContacts(raw_keys_);
  unknown_run_ = raw_state_ < 0 ? unknown_run_ + 1 : 0;
  if (raw_state_ == label_state_) {
    cand_state_ = -2;
    left_at_ = -1;
    return;
  }
  if (left_at_ < 0) left_at_ = steps_;
  if (raw_state_ != cand_state_) {
    cand_state_ = raw_state_;
    cand_since_ = steps_;
  }
  const auto debounce = static_cast<std::int64_t>(std::lround(kDebounceS * options_.physics_hz));
  if (raw_state_ >= 0 && steps_ - cand_since_ >= debounce) {
    LabelledEvent ev;
    ev.from = label_state_;
    ev.to = raw_state_;
    ev.onset_step = left_at_;
    ev.onset_s = left_at_ / options_.physics_hz;
    event_ = ev;
    label_state_ = raw_state_;
    cand_state_ = -2;
    left_at_ = -1;
  }
}

std::optional<LabelledEvent> Cell::TakeEvent() {
  auto e = event_;
  event_.reset();
  return e;
}

void Cell::Step(int n) {
  for (int k = 0; k < n; ++k) {
    ControlStep();
    mj_step(m_, d_);
    ++steps_;
    SenseStep();
    LabelStep();
    if (steps_ % steps_per_sample_ == 0) EmitSample();
  }
}

void Cell::EmitSample() {
  const double n = std::max(accum_n_, 1);
  const auto& sp = options_.sensor;
  const double ns = params_.noise_scale();
  const double qf = 2 * sp.full_scale_force_n / std::pow(2.0, sp.bits);
  const double qt = 2 * sp.full_scale_torque_nm / std::pow(2.0, sp.bits);
  Sample s;
  s.stamp_ns =
      static_cast<std::int64_t>(std::llround((sample_count_ + 1) * 1e9 / options_.sensor_hz));
  for (int i = 0; i < 6; ++i) {
    const bool force = i < 3;
    double v = accum_[i] / n - tare_[i] + bias_[i] +
               drift_[i] * (sample_count_ / options_.sensor_hz) +
               ns * (force ? sp.noise_force_n : sp.noise_torque_nm) * gauss_(rng_);
    if (faults_.spike_n != 0.0 && (i == kFx || i == kFy)) v += faults_.spike_n;
    const double fs = force ? sp.full_scale_force_n : sp.full_scale_torque_nm;
    const double qs = force ? qf : qt;
    v = std::clamp(std::round(v / qs) * qs, -fs, fs);
    if (faults_.saturate) v = std::clamp(v, -faults_.saturate_at_n, faults_.saturate_at_n);
    s.wrench[i] = v;
  }
  faults_.spike_n = 0.0;
  if (faults_.dropout_samples > 0) {
    --faults_.dropout_samples;
    s.wrench.fill(kNaN);
  }
  const Pose p = workpiece_pose();
  double vel[6];
  mj_objectVelocity(m_, d_, mjOBJ_BODY, wp_body_, vel, 0);
  s.motion = {p.x, p.y, p.theta, vel[3], vel[4], vel[2]};
  sample_ = s;
  ++sample_count_;
  accum_ = {};
  accum_n_ = 0;
}

const Sample& Cell::StepToNextSample() {
  const std::int64_t target = sample_count_ + 1;
  while (sample_count_ < target) Step(1);
  return sample_;
}

}  // namespace pmon::sim
