// The rules every TF buffer of the package applies on top of tf2, in C++: the offline
// reader (src/bag_tf_py.cpp, subt_scoring._bag_tf) and frame_aligner's listener. The
// scoring node's rospy side has the same rules in src/subt_scoring/tf_rules.py.
//
// - TfRepeats: a transform whose child already has a sample at that stamp is counted
//   per link and not handed to tf2. tf2 ignores it anyway, but prints two lines
//   (TF_REPEATED_DATA) for every one; two publishers of one transform, or a node on sim
//   time publishing faster than /clock advances, make thousands in one bag. With a
//   window (a buffer that keeps only so much), a sample older than it is skipped too
//   (tf2's TF_OLD_DATA, per sample, e.g. a looped bag's second pass behind the first).
// - TfInvalid: a transform tf2's setTransform would refuse for its values (a NaN, or a
//   quaternion whose squared norm is not within tf2's tolerance of 1: a never-normalized
//   orientation, a hand-written `0 0 0 0`) or its frame ids (a child that is its own
//   parent, an empty id) is counted per link and not handed to tf2, static or not. tf2
//   refuses it anyway, with one error line (TF_DENORMALIZED_QUATERNION, TF_NAN_INPUT,
//   TF_SELF_TRANSFORM, TF_NO_FRAME_ID) for every one. It is not normalized and accepted
//   either: tf2, rviz and every other ROS tool refuse it, and the scores stay what tf2
//   gives.
// - edgeStamp: a lookup at most `tolerance` (the coded-artifacts file's 1 us) outside
//   the samples of the chain is made at the end sample. The file keeps microseconds, TF
//   nanoseconds: a report at a run's last TF sample is otherwise "extrapolation
//   0.000000001s into the future".
#ifndef SUBT_SCORING_TF_RULES_H
#define SUBT_SCORING_TF_RULES_H

#include <geometry_msgs/Transform.h>
#include <ros/time.h>
#include <tf2/buffer_core.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <algorithm>
#include <deque>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

namespace subt_scoring
{

// The coded-artifacts file's resolution (%.6f seconds): the edge rule's tolerance.
const std::int64_t kEdgeToleranceNs = 1000;

// Samples per link ("parent -> child"), in the order the links first came.
class LinkCounts
{
public:
  // Counts one sample of `link`; true the first time for it (say so once).
  bool add(const std::string& link)
  {
    auto it = index_.find(link);
    if (it == index_.end())
    {
      index_[link] = counts_.size();
      counts_.emplace_back(link, 1);
      return true;
    }
    ++counts_[it->second].second;
    return false;
  }

  const std::vector<std::pair<std::string, long long>>& counts() const
  {
    return counts_;
  }

  void clear()
  {
    counts_.clear();
    index_.clear();
  }

private:
  std::vector<std::pair<std::string, long long>> counts_;
  std::unordered_map<std::string, std::size_t> index_;  // link -> its entry in counts_
};

// tf2's tolerance on a quaternion's squared norm (buffer_core.cpp,
// QUATERNION_NORMALIZATION_TOLERANCE, tf2 0.7: 10e-3).
const double kQuaternionTolerance = 10e-3;

// True when tf2's BufferCore::setTransform refuses `t` for its values: a NaN anywhere
// (TF_NAN_INPUT), or |w^2 + x^2 + y^2 + z^2 - 1| not below the tolerance, summed in
// tf2's order (TF_DENORMALIZED_QUATERNION; an infinite component fails it too).
inline bool tf2RefusesValues(const geometry_msgs::Transform& t)
{
  const auto& v = t.translation;
  const auto& q = t.rotation;
  if (std::isnan(v.x) || std::isnan(v.y) || std::isnan(v.z) || std::isnan(q.x) || std::isnan(q.y) ||
      std::isnan(q.z) || std::isnan(q.w))
    return true;
  return !(std::abs((q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z) - 1.0) < kQuaternionTolerance);
}

// A frame id as tf2 stores it (one leading slash dropped).
inline std::string tf2FrameName(const std::string& frame)
{
  return !frame.empty() && frame[0] == '/' ? frame.substr(1) : frame;
}

// True when tf2's BufferCore::setTransform refuses a transform for its frame ids: a
// child that is its own parent (TF_SELF_TRANSFORM) or an empty frame id
// (TF_NO_FRAME_ID, TF_NO_CHILD_FRAME_ID), compared as tf2 compares them.
inline bool tf2RefusesFrames(const std::string& parent, const std::string& child)
{
  const std::string p = tf2FrameName(parent), c = tf2FrameName(child);
  return p.empty() || c.empty() || p == c;
}

// What tf2 refuses, as a TF source's first line says it.
const char* const kRefusedWhat =
    "a parent that is its own child, an empty frame id, a NaN, or a quaternion not normalized";

class TfInvalid
{
public:
  enum Verdict
  {
    kValid,          // tf2 takes it: hand it on
    kInvalid,        // tf2 would refuse it: skip it (counted)
    kFirstInvalid,   // the same, the first time for its link (say so once)
  };

  Verdict check(const std::string& parent, const std::string& child, const geometry_msgs::Transform& t)
  {
    if (!tf2RefusesFrames(parent, child) && !tf2RefusesValues(t))
      return kValid;
    const std::string shown = (parent.empty() ? "\"\"" : parent) + " -> " + (child.empty() ? "\"\"" : child);
    return counts_.add(shown) ? kFirstInvalid : kInvalid;
  }

  // ("parent -> child", refused samples) per link, in the order they first came.
  const std::vector<std::pair<std::string, long long>>& counts() const
  {
    return counts_.counts();
  }

  void clear()
  {
    counts_.clear();
  }

private:
  LinkCounts counts_;
};

class TfRepeats
{
public:
  enum Verdict
  {
    kNew,           // a sample tf2 does not hold: insert it
    kRepeat,        // a stamp its child already has: skip it (counted)
    kFirstRepeat,   // the same, the first time for its link (say so once)
    kOld,           // older than the window the buffer keeps: skip it (tf2: TF_OLD_DATA)
  };

  // `window_ns` > 0: stamps older than the newest of a child by more than that are
  // forgotten (a buffer that keeps only so much TF: frame_aligner's); 0 keeps all.
  explicit TfRepeats(std::int64_t window_ns = 0) : window_ns_(window_ns)
  {
  }

  // `stamp` as tf2 stores it (after the conversion the caller's tf2 binding makes).
  Verdict check(const std::string& parent, const std::string& child, const ros::Time& stamp)
  {
    std::deque<std::uint64_t>& stamps = stamps_[child];  // sorted; mostly appended to
    const std::uint64_t ns = stamp.toNSec();
    if (window_ns_ > 0 && !stamps.empty() && ns + static_cast<std::uint64_t>(window_ns_) < stamps.back())
      return kOld;
    if (stamps.empty() || ns > stamps.back())
      stamps.push_back(ns);
    else
    {
      const auto at = std::lower_bound(stamps.begin(), stamps.end(), ns);
      if (at != stamps.end() && *at == ns)
        return counts_.add(parent + " -> " + child) ? kFirstRepeat : kRepeat;
      stamps.insert(at, ns);
    }
    if (window_ns_ > 0)
      while (stamps.front() + static_cast<std::uint64_t>(window_ns_) < stamps.back())
        stamps.pop_front();
    return kNew;
  }

  // ("parent -> child", repeated samples) per link, in the order they first repeated.
  const std::vector<std::pair<std::string, long long>>& counts() const
  {
    return counts_.counts();
  }

  void clear()
  {
    stamps_.clear();
    counts_.clear();
  }

private:
  std::int64_t window_ns_;
  std::unordered_map<std::string, std::deque<std::uint64_t>> stamps_;  // child -> sorted stamps (ns)
  LinkCounts counts_;
};

// The stamp to look `source` up in `target` at: `stamp` itself when tf2 can, else the
// end of the chain's samples when it lies within `tolerance_ns` of `stamp` (after the
// last sample, or before the first), found by bisection to the nanosecond. False when
// neither: tf2's own error then says why.
inline bool edgeStamp(const tf2::BufferCore& core, const std::string& target, const std::string& source,
                      const ros::Time& stamp, std::int64_t tolerance_ns, ros::Time* at)
{
  auto can = [&](std::int64_t ns) { return core.canTransform(target, source, ros::Time().fromNSec(ns)); };
  const std::int64_t t = static_cast<std::int64_t>(stamp.toNSec());
  if (can(t))
  {
    *at = stamp;
    return true;
  }
  for (const std::int64_t start : { t - tolerance_ns, t + tolerance_ns })  // the last, the first
  {
    if (start < 0 || !can(start))
      continue;
    // the samples are an interval: bisect between the covered `inside` and `t`
    std::int64_t inside = start, outside = t;
    while (std::abs(outside - inside) > 1)
    {
      const std::int64_t mid = inside + (outside - inside) / 2;
      (can(mid) ? inside : outside) = mid;
    }
    *at = ros::Time().fromNSec(static_cast<std::uint64_t>(inside));
    return true;
  }
  return false;
}

}  // namespace subt_scoring

#endif  // SUBT_SCORING_TF_RULES_H
