#pragma once
//! The immutable robot model of the manipulator-tripod.
//!
//! Frames (see docs/model.md):
//! - tripod frame O: origin on the tilt axis of the base, x along that axis, z up, y forward;
//! - base frame b: the tilting base, turned by phi about x. Base coordinates (x, u, v): x along the
//!   tilt axis, v along OA (towards the hinge A of link 1), u = v x x (forward when phi = 0).
//! Hinges: B = (OB, 0, 0), C = (-OB, 0, 0), A(phi) = (0, -OA sin phi, OA cos phi), D = (0, -OK, -DK).

#include <array>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "tripod/result.hpp"

namespace tripod {

using Vec3 = Eigen::Vector3d;

//! A closed range [min, max] in [m].
struct Range {
  double min = 0;
  double max = 0;
  bool contains(double v) const { return v >= min && v <= max; }
};

//! The hinges whose rotation is limited. Links 1 to 3 hang on the tilting base (A, B, C); link 4
//! runs from the fixed hinge D to the base at A (its end there is "A4").
enum class HingeId { A = 0, B = 1, C = 2, D = 3, A4 = 4 };
constexpr int kHingeCount = 5;
const char* hinge_name(HingeId h);
//! The link (1..4) a hinge carries.
int hinge_link(HingeId h);

//! A hinge's rotation limit: the link's direction, pointing away from the hinge, must stay within a
//! cone of half-angle `half_angle` [rad] about `axis` (a unit vector in the base frame for A, B, C, A4,
//! in the tripod frame for D).
struct HingeLimit {
  bool enabled = true;
  Vec3 axis = Vec3::UnitY();
  double half_angle = 0;
  double cos_half_angle = 1;  //!< derived: cos(half_angle)
};

//! Assembly branch: the side of the plane through A, B, C on which M lies. The working branch has the
//! gripper in front of the base (u > 0 in base coordinates), the mirror branch behind it. Every length
//! is the same for a pose and its mirror image; the machine cannot pass from one to the other without
//! the singularity where links 1-3 lie in that plane, so it works on the branch it is assembled in.
enum class Branch { working, mirror };

//! A rod's potentiometer as the DCU reads it: length = offset + counts * gain, over the 12-bit ADC's
//! counts (docs/model.md, `sensors`). A robot file without one gets the nominal map: the stroke over
//! counts 50..4045 (nominal_sensor()).
struct SensorMap {
  double offset = 0;  //!< the length at count 0 [m]
  double gain = 0;    //!< [m per count]
  bool given = false; //!< from the robot file (false: the nominal map)
};

//! The drive control unit's settings (docs/model.md, `dcu`): what the host sends the DCU besides the
//! ranges, the rods' speeds and the sensor maps. Defaults are the values every test and figure of this
//! project uses.
struct DcuSettings {
  double rate_hz = 1000;             //!< the control step's rate [Hz]
  double soft_margin = 0.002;        //!< soft limits this far inside the length ranges [m]
  double kp = 8;                     //!< position gain [1/s]
  bool contour = true;               //!< contour control (the program's clock waits for a lagging rod)
  double contour_start = 0.001;      //!< lag where the clock starts slowing [m]
  double contour_stop = 0.006;       //!< lag where it stops [m]
  double done_tolerance = 0.001;     //!< a move's end reached within this [m]
  double start_tolerance = 0.003;    //!< START: every rod this close to the program's first knot [m]
  double ramp_time = 0.25;           //!< hold and resume ramp [s]
  double starve_time = 0.1;          //!< the program's clock slows over this when knots run low [s]
  double telemetry_period = 0.01;    //!< a telemetry sample every [s]
  double watchdog = 0.1;             //!< no frame from the host for this long: a fault [s]
  double jump_max = 0.004;           //!< a reading this far from the last: a sensor fault [m]
  int adc_valid_min = 40, adc_valid_max = 4055;  //!< the sensors' valid band [counts]
  double stall_duty = 0.3;           //!< stall: a duty at least this, ...
  double stall_fraction = 0.5;       //!< ... the rod slower than this fraction of what it gives under the rated load ...
  double stall_time = 0.05;          //!< ... for this long [s]
  double hold_time = 0.5;            //!< contour control holding the clock this long: a stall [s]
  double settle_time = 1.0;          //!< a move's end not reached this long after its last knot: a stall [s]
  double lease_ramp_time = 0.05;     //!< a lapsed lease's stop [s]
  double lease_max = 1.0;            //!< the longest lease one LEASE grants [s]
  double knot_period_max = 1.0;      //!< the widest knot spacing a program may use [s]
  Range turntable{-3.1, 3.1};        //!< the turntable's angle range [rad]
  double turntable_velocity = 0.5, turntable_acceleration = 1.0;  //!< its profile's limits [rad/s, rad/s^2]
  // the turntable's drive: a maxon motor under an EPOS 70/10 (the paper names neither encoder nor gear)
  bool epos = true;                  //!< the turntable commanded through its EPOS
  double encoder_counts_per_rev = 2048;  //!< quadrature counts a motor turn (a 512-line encoder)
  double gear = 100;                 //!< motor turns per turntable turn
  double epos_timeout = 0.05;        //!< no answer from the EPOS this long: a link fault [s]
  double epos_poll = 0.01;           //!< the EPOS's state read this often when idle [s]
  // the turntable's homing (CiA 402 homing mode through the DCU: `tripod home --turntable`)
  bool home_required = true;         //!< TURNTABLE refused until the turntable is homed
  int home_method = 35;              //!< 35 on the current position, 23 / 27 to a home switch at positive / negative speed
  double home_switch_speed = 0.1;    //!< the search for the switch [rad/s]
  double home_zero_speed = 0.02;     //!< the search for the zero at the switch's edge [rad/s]
  double home_offset = 0;            //!< the angle the home position is given [rad]
  double home_timeout = 60;          //!< not homed within this: timed out [s]
};

//! The physical ranges make_robot() holds a robot to (docs/model.md, "The robot file"): wide enough for
//! any machine of this kind, from a bench model to a crane, narrow enough that a file in the wrong units
//! or with a stray exponent (m: 1e308) is refused where it enters, before it reaches a computation.
struct PhysicalRanges {
  double length_min = 1e-3;   //!< every geometric length and link length [m] (DK may be 0)
  double length_max = 100;    //!< [m]
  double mass_max = 1e6;      //!< m, m_A, m_G and any payload [kg] (the command line's --payload too)
  double force_max = 1e7;     //!< actuator.force_max [N]
  double speed_max = 10;      //!< the rods' speeds [m/s]
  double gravity_max = 100;   //!< [m/s^2]
};
inline constexpr PhysicalRanges kPhysical{};

//! A payload [kg] within [0, kPhysical.mass_max]: the one check of it, made where it enters (the
//! command line's --payload, the Python module's payload=, each library call that takes one). `what`
//! names it in the error's one line.
inline Outcome<void> check_payload(double kg, const char* what = "payload") {
  static_assert(kPhysical.mass_max == 1e6, "the message says 1e6");
  if (kg >= 0 && kg <= kPhysical.mass_max) return {};
  return Error{Error::Code::invalid_argument, std::string(what) + ": expected a mass in [0, 1e6] kg"};
}

//! What a robot file gives, in SI units; validated and completed by make_robot().
struct RobotSpec {
  std::string name = "robot";
  double OB = 0, OA = 0, OK = 0, DK = 0;          //!< geometry [m]
  std::array<Range, 4> length{};                  //!< link length ranges [m]
  double force_max = 0;                           //!< actuator force limit, push and pull [N]
  double speed_unloaded = 0;                      //!< rod speed at no load [m/s]
  double speed_full_load = 0;                     //!< rod speed at force_max [m/s]
  double m = 0, m_A = 0, m_G = 0;                 //!< masses at M, at A, payload [kg]
  double gravity = 9.81;                          //!< [m/s^2]
  bool hinge_limits = true;                       //!< false analyses with the length ranges alone
  Branch assembly = Branch::working;              //!< the branch the machine is assembled in: poses,
                                                  //!< the service area and positioning are that branch's
  std::array<HingeLimit, kHingeCount> hinge{};    //!< indexed by HingeId
  double singularity_threshold = 1e-6;            //!< below this measure a pose counts as singular
  std::array<SensorMap, 4> sensor{};              //!< the rods' potentiometers (make_robot: the nominal
                                                  //!< map where not given)
  DcuSettings dcu;                                //!< the drive control unit's settings
};

//! The nominal potentiometer map of a rod with this range: the stroke over ADC counts 50..4045.
SensorMap nominal_sensor(const Range& length);

//! The validated robot and what follows from it. Immutable: build it with make_robot().
struct Robot {
  RobotSpec spec;
  // derived
  double R_DK = 0;          //!< |OD| in the y-z plane: hypot(OK, DK) [m]
  double psi = 0;           //!< atan2(DK, OK) [rad]
  double sin_psi = 0, cos_psi = 1;
  Range phi_range;          //!< the phi interval that link 4's range (and its hinges) allow [rad]
  Range phi_range_lengths;  //!< the phi interval that link 4's length range alone allows [rad]
  // constants of the closed-form kinematics
  double inv_4OB = 0;       //!< 1 / (4 OB)
  double inv_2OA = 0;       //!< 1 / (2 OA)
  double c_l4 = 0;          //!< OK^2 + DK^2 + OA^2
  double inv_2OA_R = 0;     //!< 1 / (2 OA R_DK)

  const Range& length(int link) const { return spec.length[link - 1]; }
  bool hinge_active(HingeId h) const {
    return spec.hinge_limits && spec.hinge[static_cast<int>(h)].enabled;
  }
  const HingeLimit& hinge(HingeId h) const { return spec.hinge[static_cast<int>(h)]; }
};

//! Validates a spec and derives the rest. Every error names the field and what was expected.
Outcome<Robot> make_robot(const RobotSpec& spec);

//! The seed paper's robot (the same as config/paper.yaml), for tests and examples.
RobotSpec paper_spec();

}  // namespace tripod
