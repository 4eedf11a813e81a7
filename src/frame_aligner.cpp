// frame_aligner: aligns the SLAM map frame to the surveyed darpa frame on the
// fiducials seen in a coded-artifacts file.
//
// Each fiducial observation (a fiducial_<id> line of ~artifacts: a point in a robot
// frame at a stamp) is placed in ~map_frame through tf2 at exactly its stamp, and
// matched with the surveyed position of that fiducial in ~fiducials (darpa frame).
// After every observation, T_darpa_map is fitted (Umeyama) on the latest sighting of
// each fiducial held, and the step is appended to the latched ~alignment_history;
// a valid step is also broadcast as the static TF darpa -> map.
//
// TF comes in through the node's own listener (onTf) with the package's TF rules
// (cpp/include/subt_scoring/tf_rules.h): a sample whose stamp its child already has is
// counted per link, not given to tf2 (which would print two lines for each), and an
// observation TF has passed by ~tf_timeout is placed with the edge rule (at most 1 us
// outside the chain's samples is at their end). "TF has passed" is the newest stamp
// received, not the clock: TF that lags the clock (fast playback) is waited for.
//
// Parameters (private): see AlignerConfig / loadConfig below.
#include <ros/ros.h>
#include <geometry_msgs/TransformStamped.h>
#include <tf2/LinearMath/Quaternion.h>
#include <tf2/LinearMath/Transform.h>
#include <tf2/LinearMath/Vector3.h>
#include <tf2/exceptions.h>
#include <tf2_ros/buffer.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <subt_scoring/AlignmentHistory.h>
#include <subt_scoring/FiducialAlignment.h>
#include <subt_scoring/aligner_inputs.h>
#include <subt_scoring/tf_rules.h>
#include <subt_scoring/umeyama.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace subt_scoring
{
namespace
{

struct AlignerConfig
{
  std::string fiducials_path;  // ~fiducials (required)
  std::string artifacts_path;  // ~artifacts (required)
  std::string map_frame = "map";
  std::string darpa_frame = "darpa";
  bool initialize_flat = false;           // keep only the yaw of the fit
  bool yaw_only = false;                  // 4-DoF (x, y, z, yaw) least squares instead
  double reject_outliers = 0.0;           // drop fiducials whose leave-one-out residual exceeds this (m); 0: off
  bool use_optical_frame_report = false;  // true: xc yc zc in image_frame; false: xb yb zb in report_frame
  double tf_timeout = 5.0;                // ROS seconds past a stamp before giving up on its TF ...
  double tf_wall_timeout = 2.0;           // ... and wall seconds since ROS time first passed it
  int min_fiducials = 3;

  FiducialSurvey survey;
  std::vector<CodedReport> observations;  // fiducial lines, sorted by (time, file order)
};

std::string numberText(double x)
{
  std::ostringstream out;
  out << x;
  return out.str();
}

std::string stampText(const ros::Time& t)
{
  std::ostringstream out;
  out << t.sec << "." << std::setw(9) << std::setfill('0') << t.nsec;
  return out.str();
}

// Reads a private parameter if set; a value of the wrong type is an error, not the
// default in disguise.
template <typename T>
bool readParam(const ros::NodeHandle& pnh, const std::string& name, T* value, const char* type,
               std::vector<std::string>* errors)
{
  if (!pnh.hasParam(name))
    return false;
  if (!pnh.getParam(name, *value))
  {
    errors->push_back("~" + name + " must be " + type);
    return false;
  }
  return true;
}

bool validFrame(const std::string& frame) { return !frame.empty() && frame[0] != '/'; }

// Reads and validates every parameter together, then the two input files.
// Returns false with a one-line message on any problem.
bool loadConfig(const ros::NodeHandle& pnh, AlignerConfig* config, std::string* error)
{
  AlignerConfig& c = *config;
  std::vector<std::string> errors;
  if (!pnh.hasParam("fiducials"))
    errors.push_back("required parameter ~fiducials (the fiducial ground truth file) is not set");
  else if (readParam(pnh, "fiducials", &c.fiducials_path, "a string (path)", &errors) && c.fiducials_path.empty())
    errors.push_back("~fiducials is empty");
  if (!pnh.hasParam("artifacts"))
    errors.push_back("required parameter ~artifacts (the coded-artifacts file) is not set");
  else if (readParam(pnh, "artifacts", &c.artifacts_path, "a string (path)", &errors) && c.artifacts_path.empty())
    errors.push_back("~artifacts is empty");
  readParam(pnh, "map_frame", &c.map_frame, "a string", &errors);
  readParam(pnh, "darpa_frame", &c.darpa_frame, "a string", &errors);
  readParam(pnh, "initialize_flat", &c.initialize_flat, "a bool", &errors);
  readParam(pnh, "yaw_only", &c.yaw_only, "a bool", &errors);
  readParam(pnh, "reject_outliers", &c.reject_outliers, "a number (metres, 0 = off)", &errors);
  readParam(pnh, "use_optical_frame_report", &c.use_optical_frame_report, "a bool", &errors);
  readParam(pnh, "tf_timeout", &c.tf_timeout, "a number (seconds)", &errors);
  readParam(pnh, "tf_wall_timeout", &c.tf_wall_timeout, "a number (seconds)", &errors);
  readParam(pnh, "min_fiducials", &c.min_fiducials, "an integer", &errors);

  if (!validFrame(c.map_frame))
    errors.push_back("~map_frame '" + c.map_frame + "' is not a tf2 frame id (empty or starting with '/')");
  if (!validFrame(c.darpa_frame))
    errors.push_back("~darpa_frame '" + c.darpa_frame + "' is not a tf2 frame id (empty or starting with '/')");
  if (c.map_frame == c.darpa_frame)
    errors.push_back("~map_frame and ~darpa_frame are both '" + c.map_frame + "'");
  if (!std::isfinite(c.tf_timeout) || c.tf_timeout < 0.0)
    errors.push_back("~tf_timeout must be a finite number >= 0, got " + numberText(c.tf_timeout));
  if (!std::isfinite(c.tf_wall_timeout) || c.tf_wall_timeout < 0.0)
    errors.push_back("~tf_wall_timeout must be a finite number >= 0, got " + numberText(c.tf_wall_timeout));
  if (c.initialize_flat && c.yaw_only)
    errors.push_back("~initialize_flat and ~yaw_only both set: choose one (yaw_only is the exact 4-DoF fit, "
                     "initialize_flat zeroes roll and pitch of the full fit)");
  if (!std::isfinite(c.reject_outliers) || c.reject_outliers < 0.0)
    errors.push_back("~reject_outliers must be a finite number >= 0 (metres; 0 = off), got " +
                     numberText(c.reject_outliers));
  if (c.min_fiducials < 3)
    errors.push_back("~min_fiducials must be >= 3 (a rigid alignment needs 3 non-collinear points), got " +
                     std::to_string(c.min_fiducials));

  if (errors.empty())
  {
    try
    {
      c.survey = readFiducialSurvey(c.fiducials_path);
      c.observations = fiducialObservations(readCodedArtifacts(c.artifacts_path));
    }
    catch (const InputError& e)
    {
      errors.push_back(e.what());
    }
  }
  if (errors.empty() && static_cast<int>(c.survey.fiducials.size()) < c.min_fiducials)
    errors.push_back(c.fiducials_path + " surveys " + std::to_string(c.survey.fiducials.size()) +
                     " fiducials, fewer than ~min_fiducials = " + std::to_string(c.min_fiducials) +
                     ": the alignment could never be valid");

  if (!errors.empty())
  {
    std::ostringstream out;
    for (std::size_t i = 0; i < errors.size(); ++i)
      out << (i ? "; " : "") << errors[i];
    *error = out.str();
    return false;
  }
  return true;
}

class FrameAligner
{
public:
  FrameAligner(ros::NodeHandle& nh, ros::NodeHandle& pnh, AlignerConfig config)
    : config_(std::move(config))
    , tf_buffer_(ros::Duration(config_.tf_timeout + 30.0))  // keep TF at least as long as we may wait on it
    , repeats_(static_cast<std::int64_t>((config_.tf_timeout + 30.0) * 1e9))
  {
    // before ~alignment_history: see below
    tf_sub_ = nh.subscribe<tf2_msgs::TFMessage>(
        "/tf", 10000, [this](const ros::MessageEvent<tf2_msgs::TFMessage const>& e) { onTf(e, false); });
    tf_static_sub_ = nh.subscribe<tf2_msgs::TFMessage>(
        "/tf_static", 100, [this](const ros::MessageEvent<tf2_msgs::TFMessage const>& e) { onTf(e, true); });
    for (const SurveyedFiducial& f : config_.survey.fiducials)
      surveyed_names_ += (surveyed_names_.empty() ? "" : ", ") + f.label;
    // Other nodes take this publisher's existence as "the aligner is ready", so the
    // tf2 listener above (and the broadcaster) exist before it.
    static_broadcaster_.reset(new tf2_ros::StaticTransformBroadcaster());
    history_pub_ = pnh.advertise<AlignmentHistory>("alignment_history", 10, true);
    ROS_INFO("frame_aligner: %zu fiducial observations in %s, %zu surveyed fiducials in %s; aligning %s to %s%s",
             config_.observations.size(), config_.artifacts_path.c_str(), config_.survey.fiducials.size(),
             config_.fiducials_path.c_str(), config_.map_frame.c_str(), config_.darpa_frame.c_str(),
             config_.initialize_flat ? " (yaw only)" : "");
    if (config_.observations.empty())
      ROS_WARN("frame_aligner: %s has no fiducial observations; the alignment will never be valid",
               config_.artifacts_path.c_str());
    first_passed_wall_.resize(config_.observations.size());
    publishHistory();
    timer_ = nh.createWallTimer(ros::WallDuration(1.0 / 50.0), &FrameAligner::onTimer, this);
  }

private:
  struct Sighting
  {
    Eigen::Vector3d map_point;
    Eigen::Vector3d darpa_point;
  };

  // tf2_ros's listener's job, with the TF rules: each sample to the buffer once.
  void onTf(const ros::MessageEvent<tf2_msgs::TFMessage const>& event, bool is_static)
  {
    const ros::Time now = ros::Time::now();
    if (now < last_tf_update_)
    {
      ROS_WARN("frame_aligner: ROS time jumped back: clearing the TF buffer");
      tf_buffer_.clear();
      repeats_.clear();
      invalid_.clear();
      latest_tf_ = ros::Time();
    }
    last_tf_update_ = now;
    const std::string authority = event.getPublisherName();  // the callerid of the connection
    for (const geometry_msgs::TransformStamped& t : event.getMessage()->transforms)
    {
      // tf2 strips a leading slash from the frame ids it stores
      const std::string parent = stripSlash(t.header.frame_id), child = stripSlash(t.child_frame_id);
      const auto validity = invalid_.check(parent, child, values(t.transform));
      if (validity == TfInvalid::kFirstInvalid)
        ROS_WARN("frame_aligner: TF %s -> %s has a frame or value tf2 refuses (first at t=%s: quaternion %g %g "
                 "%g %g, translation %g %g %g; %s): such samples are counted, not read (scoring_node says how "
                 "many)",
                 parent.c_str(), child.c_str(), stampText(t.header.stamp).c_str(), t.transform.rotation.x,
                 t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w,
                 t.transform.translation.x, t.transform.translation.y, t.transform.translation.z,
                 subt_scoring::kRefusedWhat);
      if (validity != TfInvalid::kValid)
        continue;
      if (!is_static)
      {
        const auto verdict = repeats_.check(parent, child, t.header.stamp.toNSec());
        if (verdict == TfRepeats::kFirstRepeat)
          ROS_WARN("frame_aligner: TF %s -> %s repeats a stamp it already has (first at t=%s): repeats "
                   "are counted, not read again (scoring_node says how many)",
                   parent.c_str(), child.c_str(), stampText(t.header.stamp).c_str());
        if (verdict == TfRepeats::kOld)
          ROS_WARN_THROTTLE(10.0, "frame_aligner: TF %s -> %s at t=%s is older than the %.0f s kept: ignored",
                            parent.c_str(), child.c_str(), stampText(t.header.stamp).c_str(),
                            config_.tf_timeout + 30.0);
        if (verdict != TfRepeats::kNew)
          continue;
        latest_tf_ = std::max(latest_tf_, t.header.stamp);
      }
      try
      {
        tf_buffer_.setTransform(t, authority, is_static);
      }
      catch (const tf2::TransformException& e)
      {
        ROS_WARN_THROTTLE(10.0, "frame_aligner: TF %s -> %s not taken: %s", t.header.frame_id.c_str(),
                          t.child_frame_id.c_str(), e.what());
      }
    }
  }

  // a transform's values as the TF rules take them
  static TfTransform values(const geometry_msgs::Transform& t)
  {
    TfTransform out;
    out.translation[0] = t.translation.x;
    out.translation[1] = t.translation.y;
    out.translation[2] = t.translation.z;
    out.rotation[0] = t.rotation.x;
    out.rotation[1] = t.rotation.y;
    out.rotation[2] = t.rotation.z;
    out.rotation[3] = t.rotation.w;
    return out;
  }

  static std::string stripSlash(const std::string& frame)
  {
    return frame.substr(std::min(frame.find_first_not_of('/'), frame.size()));
  }

  void onTimer(const ros::WallTimerEvent&)
  {
    const ros::Time now = ros::Time::now();
    if (!last_now_.isZero() && now + ros::Duration(1.0) < last_now_)
    {
      ROS_WARN("frame_aligner: ROS time jumped back from %s to %s (bag looped?): starting over",
               stampText(last_now_).c_str(), stampText(now).c_str());
      startOver();
    }
    last_now_ = now;

    // Note when ROS time first passes each stamp, queued or not (for ~tf_wall_timeout).
    const ros::WallTime wall_now = ros::WallTime::now();
    while (passed_ < config_.observations.size() && stampOf(config_.observations[passed_]) <= now)
      first_passed_wall_[passed_++] = wall_now;

    while (next_ < passed_)
    {
      const CodedReport& obs = config_.observations[next_];
      if (!process(obs, stampOf(obs), now, &first_passed_wall_[next_]))
        return;  // its TF may still come
      ++next_;
      head_chain_ = ros::Time();
      at_risk_ = false;
    }
  }

  static ros::Time stampOf(const CodedReport& obs) { return ros::Time(obs.time.sec, obs.time.nsec); }

  // Returns false while the observation must wait for its TF.
  // `waiting_since`: when ROS time first passed its stamp, moved on whenever its chain
  // gets newer TF (a SLAM that lags the bag is waited for).
  bool process(const CodedReport& obs, const ros::Time& stamp, const ros::Time& now, ros::WallTime* waiting_since)
  {
    const std::string& frame = config_.use_optical_frame_report ? obs.image_frame : obs.report_frame;
    const Eigen::Vector3d& point = config_.use_optical_frame_report ? obs.image_point : obs.report_point;

    const SurveyedFiducial* surveyed = config_.survey.find(obs.label);
    if (!surveyed)
    {
      step(obs, stamp, false,
           obs.label + " is not in the fiducials file " + config_.fiducials_path + " (surveyed: " + surveyed_names_ +
               ")");
      return true;
    }

    std::string tf_error;
    // TF's own time: the newest stamp received, or the clock if that is older
    const ros::Time tf_now = std::min(now, latest_tf_);
    const bool passed = tf_now > stamp + ros::Duration(config_.tf_timeout);
    ros::Time at = stamp;
    bool found = tf_buffer_.canTransform(config_.map_frame, frame, stamp, &tf_error);
    const auto can = [&](std::uint64_t ns) {
      return tf_buffer_.canTransform(config_.map_frame, frame, ros::Time().fromNSec(ns));
    };
    std::uint64_t edge_ns = 0;
    if (!found && passed && edgeStamp(can, stamp.toNSec(), kEdgeToleranceNs, &edge_ns))
    {
      found = true;
      at = ros::Time().fromNSec(edge_ns);
    }
    if (found)
    {
      try
      {
        // At exactly the observation's stamp (or, by the edge rule, the end sample within
        // 1 us of it), never the latest transform.
        const geometry_msgs::TransformStamped tf = tf_buffer_.lookupTransform(config_.map_frame, frame, at);
        const tf2::Transform map_from_frame(
            tf2::Quaternion(tf.transform.rotation.x, tf.transform.rotation.y, tf.transform.rotation.z,
                            tf.transform.rotation.w),
            tf2::Vector3(tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z));
        const tf2::Vector3 p = map_from_frame * tf2::Vector3(point.x(), point.y(), point.z());
        sightings_[surveyed->id] = Sighting{ Eigen::Vector3d(p.x(), p.y(), p.z()), surveyed->position };
        step(obs, stamp, true, "");
        return true;
      }
      catch (const tf2::TransformException& e)
      {
        tf_error = e.what();
      }
    }

    ros::Time chain;
    std::string ignored;
    const ros::WallTime wall_now = ros::WallTime::now();
    if (tf_buffer_._getLatestCommonTime(tf_buffer_._lookupFrameNumber(config_.map_frame),
                                        tf_buffer_._lookupFrameNumber(frame), chain, &ignored) == 0 &&
        chain != head_chain_)
    {
      if (!head_chain_.isZero())
      {
        *waiting_since = wall_now;
        if (at_risk_)  // the quiet stretches that count: those of a sighting that could be given up
          longest_quiet_ = std::max(longest_quiet_, (wall_now - last_arrival_).toSec());
        last_arrival_ = wall_now;
      }
      head_chain_ = chain;
    }
    if (passed && !at_risk_)
    {
      at_risk_ = true;
      last_arrival_ = wall_now;
    }
    // ~tf_wall_timeout, or five times the longest quiet stretch seen between two advances
    // of a waiting sighting's chain (a loaded machine's wait grows with it; as
    // core.patience.Patience in the scoring node)
    const double silence = std::max(config_.tf_wall_timeout, kQuietFactor * longest_quiet_);
    const double waited_wall = (wall_now - *waiting_since).toSec();
    if (passed && waited_wall >= silence)
    {
      std::ostringstream reason;
      reason << "no transform from " << frame << " to " << config_.map_frame << " at stamp " << stampText(stamp)
             << " within " << config_.tf_timeout << " s of TF time and " << silence
             << " s wall time: " << (tf_error.empty() ? "(tf2 gave no error message)" : tf_error);
      step(obs, stamp, false, reason.str());
      return true;
    }
    return false;
  }

  // Appends the step after one processed observation and publishes the history.
  void step(const CodedReport& obs, const ros::Time& stamp, bool used, const std::string& observation_reason)
  {
    FiducialAlignment s;
    s.header.stamp = stamp;
    s.header.frame_id = config_.darpa_frame;
    s.map_frame = config_.map_frame;
    s.step = static_cast<uint32_t>(history_.steps.size() + 1);
    s.observation = obs.label;
    s.observation_used = used;
    s.observation_reason = observation_reason;
    s.transform.rotation.w = 1.0;
    if (!used)
      ROS_WARN("frame_aligner: step %u: %s (line %d) not used: %s", s.step, obs.label.c_str(), obs.line,
               observation_reason.c_str());

    std::vector<std::string> held;
    for (const auto& kv : sightings_)
      held.push_back(std::string(kFiducialPrefix) + std::to_string(kv.first));

    if (static_cast<int>(sightings_.size()) < config_.min_fiducials)
    {
      std::ostringstream reason;
      reason << "holding " << sightings_.size() << " of the " << config_.min_fiducials
             << " fiducials needed (~min_fiducials)";
      for (std::size_t i = 0; i < held.size(); ++i)
        reason << (i ? ", " : ": ") << held[i];
      s.valid = false;
      s.reason = reason.str();
    }
    else
    {
      Eigen::Matrix3Xd src(3, sightings_.size()), dst(3, sightings_.size());
      int i = 0;
      for (const auto& kv : sightings_)
      {
        src.col(i) = kv.second.map_point;
        dst.col(i) = kv.second.darpa_point;
        ++i;
      }
      try
      {
        const AlignmentModel model = config_.yaw_only ? AlignmentModel::YawOnly
                                     : config_.initialize_flat ? AlignmentModel::Flat
                                                               : AlignmentModel::Full;
        const FiducialFit f = fitFiducials(src, dst, model, config_.reject_outliers);
        const RigidTransform& T = f.transform;
        s.valid = true;
        s.model = config_.yaw_only ? "yaw" : config_.initialize_flat ? "flat" : "full";
        double sq = 0.0;
        for (int k : f.used)
        {
          s.fiducials.push_back(held[k]);
          s.residuals.push_back(f.residuals(k));
          s.leave_one_out.push_back(f.leave_one_out(k));
          sq += f.residuals(k) * f.residuals(k);
        }
        for (int k : f.rejected)
        {
          s.rejected.push_back(held[k]);
          s.rejected_residuals.push_back(f.residuals(k));
        }
        s.rms_residual = std::sqrt(sq / static_cast<double>(f.used.size()));
        s.collinearity = f.collinearity;
        s.planarity = f.planarity;
        const Eigen::Quaterniond q(T.rotation);
        s.transform.translation.x = T.translation.x();
        s.transform.translation.y = T.translation.y();
        s.transform.translation.z = T.translation.z();
        s.transform.rotation.x = q.x();
        s.transform.rotation.y = q.y();
        s.transform.rotation.z = q.z();
        s.transform.rotation.w = q.w();
      }
      catch (const AlignmentError& e)
      {
        s.valid = false;
        s.reason = e.what();
      }
    }

    history_.steps.push_back(s);
    publishHistory();

    if (s.valid)
    {
      geometry_msgs::TransformStamped tf;
      tf.header.stamp = stamp;
      tf.header.frame_id = config_.darpa_frame;
      tf.child_frame_id = config_.map_frame;
      tf.transform = s.transform;
      static_broadcaster_->sendTransform(tf);
      ROS_INFO("frame_aligner: step %u (%s at %s): %s -> %s aligned on %zu fiducials:", s.step, obs.label.c_str(),
               stampText(stamp).c_str(), config_.darpa_frame.c_str(), config_.map_frame.c_str(), held.size());
      for (std::size_t k = 0; k < s.fiducials.size(); ++k)
        ROS_INFO("frame_aligner:   %s residual %.4f m, leave-one-out %.4f m", s.fiducials[k].c_str(),
                 s.residuals[k], s.leave_one_out[k]);
      for (std::size_t k = 0; k < s.rejected.size(); ++k)
        ROS_WARN("frame_aligner:   %s rejected as an outlier: %.4f m off the fit of the others",
                 s.rejected[k].c_str(), s.rejected_residuals[k]);
      ROS_INFO("frame_aligner:   rms residual %.4f m (collinearity %.3f, planarity %.3f)", s.rms_residual,
               s.collinearity, s.planarity);
    }
    else
    {
      ROS_INFO("frame_aligner: step %u (%s at %s): not valid: %s", s.step, obs.label.c_str(),
               stampText(stamp).c_str(), s.reason.c_str());
    }
  }

  void publishHistory()
  {
    history_.header.stamp = ros::Time::now();
    history_.header.frame_id = config_.darpa_frame;
    history_.observations_total = static_cast<uint32_t>(config_.observations.size());
    history_pub_.publish(history_);
  }

  void startOver()
  {
    head_chain_ = ros::Time();
    at_risk_ = false;
    sightings_.clear();
    history_.steps.clear();
    next_ = 0;
    passed_ = 0;
    publishHistory();
  }

  const AlignerConfig config_;
  std::string surveyed_names_;
  tf2_ros::Buffer tf_buffer_;
  TfRepeats repeats_;
  TfInvalid invalid_;
  ros::Subscriber tf_sub_, tf_static_sub_;
  ros::Time latest_tf_;       // the newest stamp of a dynamic transform received
  ros::Time last_tf_update_;  // the clock at the last TF message (for jumps back)
  std::unique_ptr<tf2_ros::StaticTransformBroadcaster> static_broadcaster_;
  ros::Publisher history_pub_;
  ros::WallTimer timer_;

  AlignmentHistory history_;
  std::map<int, Sighting> sightings_;  // tag id -> latest used sighting
  std::size_t next_ = 0;                      // next observation to process
  std::size_t passed_ = 0;                    // observations whose stamp ROS time has passed
  std::vector<ros::WallTime> first_passed_wall_;  // per observation: when ROS time first passed its stamp
  ros::Time head_chain_;  // the latest TF the next observation's chain had, when last seen
  bool at_risk_ = false;          // the next observation is tf_timeout past in TF time
  ros::WallTime last_arrival_;    // when its chain last got newer TF (or it became at risk)
  double longest_quiet_ = 0.0;    // the longest wall gap between two such advances
  static constexpr double kQuietFactor = 5.0;
  ros::Time last_now_;
};

}  // namespace
}  // namespace subt_scoring

int main(int argc, char** argv)
{
  std::setvbuf(stdout, nullptr, _IOLBF, BUFSIZ);  // ROS_INFO lines in order in log files too
  ros::init(argc, argv, "frame_aligner");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  subt_scoring::AlignerConfig config;
  std::string error;
  if (!subt_scoring::loadConfig(pnh, &config, &error))
  {
    ROS_FATAL("frame_aligner: %s", error.c_str());
    return 1;
  }
  subt_scoring::FrameAligner aligner(nh, pnh, std::move(config));
  ros::spin();
  return 0;
}
