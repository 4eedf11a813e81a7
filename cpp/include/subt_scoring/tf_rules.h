// The rules every TF buffer of the package applies on top of tf2's, in C++: the offline
// reader (cpp/src/bag_tf_py.cpp, subt_scoring._bag_tf, over tf_buffer.h's TfBuffer) and
// frame_aligner's listener (over tf2_ros). No ROS type here: stamps are nanoseconds as
// tf2 stores them, a buffer is asked through a callable. The scoring node's rospy side
// has the same rules in src/subt_scoring/core/tf_rules.py.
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

#include <subt_scoring/tf_buffer.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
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

  // (tf_buffer.h has tf2's rules)
  Verdict check(const std::string& parent, const std::string& child, const TfTransform& t)
  {
    if (!tfRefusesFrames(parent, child) && !tfRefusesValues(t))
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

  // `stamp_ns` as tf2 stores it (after the conversion the caller's tf2 binding makes).
  Verdict check(const std::string& parent, const std::string& child, std::uint64_t stamp_ns)
  {
    std::deque<std::uint64_t>& stamps = stamps_[child];  // sorted; mostly appended to
    const std::uint64_t ns = stamp_ns;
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

// The stamp to look a chain up at: `stamp_ns` itself when the buffer can (`can(ns)`:
// its canTransform at that stamp), else the end of the chain's samples when it lies
// within `tolerance_ns` of `stamp_ns` (after the last sample, or before the first),
// found by bisection to the nanosecond. False when neither: the buffer's own error
// then says why.
template <typename CanTransform>
bool edgeStamp(const CanTransform& can, std::uint64_t stamp_ns, std::int64_t tolerance_ns, std::uint64_t* at)
{
  const std::int64_t t = static_cast<std::int64_t>(stamp_ns);
  if (can(stamp_ns))
  {
    *at = stamp_ns;
    return true;
  }
  for (const std::int64_t start : { t - tolerance_ns, t + tolerance_ns })  // the last, the first
  {
    if (start < 0 || !can(static_cast<std::uint64_t>(start)))
      continue;
    // the samples are an interval: bisect between the covered `inside` and `t`
    std::int64_t inside = start, outside = t;
    while (std::abs(outside - inside) > 1)
    {
      const std::int64_t mid = inside + (outside - inside) / 2;
      (can(static_cast<std::uint64_t>(mid)) ? inside : outside) = mid;
    }
    *at = static_cast<std::uint64_t>(inside);
    return true;
  }
  return false;
}

}  // namespace subt_scoring

#endif  // SUBT_SCORING_TF_RULES_H
