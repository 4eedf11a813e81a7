// An offline TF buffer with tf2's semantics and no ROS: the buffer behind offline
// scoring (subt_scoring._bag_tf), in place of tf2::BufferCore.
//
// Its specification is tf2's BufferCore as ROS Noetic ships it (geometry2 0.7.6:
// buffer_core.cpp, cache.cpp, static_cache.cpp), rule for rule and operation for
// operation, so that a lookup gives tf2's very numbers (test/test_tf_parity.cpp checks
// it against tf2 on every test bag):
// - frames are named as tf2 stores them: one leading slash of a transform's frame ids
//   is dropped; a lookup's frame ids are taken as given (a leading slash is an error);
// - each child frame has one cache, made by its first transform: a static one (the
//   first was static: one sample, valid at every stamp, a later transform of the child
//   replaces it) or a timed one (its samples by stamp; a later static transform of the
//   child is one more timed sample). The parent is a sample's: it may change over time;
// - a timed cache refuses a sample at a stamp it already has (tf2's TF_REPEATED_DATA)
//   and one older than its newest by more than the cache time (TF_OLD_DATA); after
//   each sample taken it forgets the samples older than the newest by more than the
//   cache time;
// - a lookup at a stamp between two samples interpolates them (translation linearly,
//   rotation by tf2's shortest-path slerp, the quaternions as stored: not normalized),
//   unless their parents differ: then the older sample, unchanged. A stamp equal to
//   the newest or the oldest sample is that sample; with one sample only its stamp is
//   covered; other stamps outside the samples are extrapolation errors ("... into the
//   past / future"), worded as tf2 words them;
// - stamp 0 means the latest common time of the chain (the static links not counted);
// - tf2's lookup, connectivity, extrapolation and invalid-argument errors, as TfError
//   of that kind, with tf2's messages; canTransform gives tf2's error text.
//
// Stamps are nanoseconds as ros::Time holds them (uint32 seconds and nanoseconds);
// tf2StampNs makes the stamp tf2_py stores for a message's (double seconds and back).
// Compile with -ffp-contract=off (the core's CMake does): the same bits on every
// processor.
#ifndef SUBT_SCORING_TF_BUFFER_H
#define SUBT_SCORING_TF_BUFFER_H

#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

namespace subt_scoring
{

// ------------------------------------------------------------------ time, as ros::Time

const std::uint64_t kNsPerSecond = 1000000000ULL;

// ros::Time::fromSec(t) as nanoseconds; throws std::runtime_error outside uint32 seconds.
std::uint64_t stampFromSec(double t);

// The stamp tf2_py stores for a message stamp (sec, nsec): rospy's to_sec(), then
// ros::Time::fromSec. The scoring node's tf2_py does this to every stamp it passes.
std::uint64_t tf2StampNs(std::uint32_t sec, std::uint32_t nsec);

// ros::Time::toSec() of a stamp.
double stampToSec(std::uint64_t stamp_ns);

// ros::Duration::fromSec(d) as nanoseconds; throws std::runtime_error outside int32 seconds.
std::int64_t durationFromSec(double d);

// ros::Duration::toSec() of a duration in nanoseconds.
double durationToSec(std::int64_t duration_ns);

// ---------------------------------------------------------------- transforms, errors

struct TfTransform
{
  double translation[3] = {0.0, 0.0, 0.0};
  double rotation[4] = {0.0, 0.0, 0.0, 1.0};  // x y z w
};

// tf2's tolerance on a quaternion's squared norm (buffer_core.cpp,
// QUATERNION_NORMALIZATION_TOLERANCE: 10e-3).
const double kQuaternionTolerance = 10e-3;

// True when tf2's setTransform refuses a transform for its values: a NaN anywhere
// (TF_NAN_INPUT), or |w^2 + x^2 + y^2 + z^2 - 1| not below the tolerance, summed in that
// order (TF_DENORMALIZED_QUATERNION; an infinite component fails it too).
inline bool tfRefusesValues(const TfTransform& t)
{
  const double* v = t.translation;
  const double* q = t.rotation;
  if (std::isnan(v[0]) || std::isnan(v[1]) || std::isnan(v[2]) || std::isnan(q[0]) || std::isnan(q[1]) ||
      std::isnan(q[2]) || std::isnan(q[3]))
    return true;
  return !(std::abs((q[3] * q[3] + q[0] * q[0] + q[1] * q[1] + q[2] * q[2]) - 1.0) < kQuaternionTolerance);
}

// A frame id as tf2 stores a transform's (one leading slash dropped).
inline std::string tfFrameName(const std::string& frame)
{
  return !frame.empty() && frame[0] == '/' ? frame.substr(1) : frame;
}

// True when tf2's setTransform refuses a transform for its frame ids: a child that is
// its own parent (TF_SELF_TRANSFORM) or an empty frame id (TF_NO_FRAME_ID,
// TF_NO_CHILD_FRAME_ID), compared as tf2 stores them.
inline bool tfRefusesFrames(const std::string& parent, const std::string& child)
{
  const std::string p = tfFrameName(parent), c = tfFrameName(child);
  return p.empty() || c.empty() || p == c;
}

// A failed lookup, of the kind of tf2's exception for it.
class TfError : public std::runtime_error
{
public:
  enum Kind
  {
    kLookup,           // tf2::LookupException: a frame that does not exist, a loop
    kConnectivity,     // tf2::ConnectivityException: two trees
    kExtrapolation,    // tf2::ExtrapolationException: a stamp outside the samples
    kInvalidArgument,  // tf2::InvalidArgumentException: an empty or '/'-led frame id
  };

  TfError(Kind kind, const std::string& what) : std::runtime_error(what), kind_(kind)
  {
  }

  Kind kind() const
  {
    return kind_;
  }

private:
  Kind kind_;
};

// ------------------------------------------------------------------------- the buffer

class TfBuffer
{
public:
  // What setTransform did with a transform.
  enum Insert
  {
    kTaken,
    kRefusedFrames,  // a child that is its own parent, an empty frame id
    kRefusedValues,  // a NaN, a quaternion not normalized
    kOld,            // older than the cache time behind the child's newest sample
    kRepeated,       // a stamp the child's samples already have
  };

  // tf2::BufferCore(ros::Duration(cache_time_s)).
  explicit TfBuffer(double cache_time_s);
  ~TfBuffer();
  TfBuffer(const TfBuffer&) = delete;
  TfBuffer& operator=(const TfBuffer&) = delete;

  // tf2's setTransform (taken when it returns kTaken); frame ids as the message has
  // them, the stamp as tf2 stores it (tf2StampNs).
  Insert setTransform(const std::string& parent, const std::string& child, std::uint64_t stamp_ns,
                      const TfTransform& transform, bool is_static);

  // tf2's canTransform(target, source, time, &error): why not in *error (appended to
  // for a frame that does not exist, as tf2 does; empty for a frame id tf2 only warns
  // about: empty, or with a leading slash).
  bool canTransform(const std::string& target, const std::string& source, std::uint64_t stamp_ns,
                    std::string* error = nullptr) const;

  // tf2's lookupTransform: source in target at the stamp (0: the latest common time),
  // the stamp it was looked up at in *at. Throws TfError.
  TfTransform lookupTransform(const std::string& target, const std::string& source, std::uint64_t stamp_ns,
                              std::uint64_t* at = nullptr) const;

  // tf2's _frameExists: some transform taken or refused for its age named it (tf2's
  // placeholder "NO_PARENT" exists too).
  bool frameExists(const std::string& frame) const;

  // tf2's clear(): every timed cache emptied (the static ones and the frames kept).
  void clear();

  struct Sample;
  class Cache;

private:
  enum Walk
  {
    kNoError,
    kLookupError,
    kConnectivityError,
    kExtrapolationError,
  };
  template <typename Accumulator>
  Walk walkToTopParent(Accumulator& f, std::uint64_t time, std::uint32_t target, std::uint32_t source,
                       std::string* error) const;
  Walk latestCommonTime(std::uint32_t target, std::uint32_t source, std::uint64_t* time, std::string* error) const;
  const Cache* cacheOf(std::uint32_t id) const;
  std::uint32_t frameNumber(const std::string& frame) const;
  std::uint32_t frameNumberOrInsert(const std::string& frame);
  std::uint32_t validFrame(const char* argument, const std::string& frame) const;
  std::string connectivityError(std::uint32_t source, std::uint32_t target) const;
  std::string loopError() const;

  std::int64_t cache_time_ns_;
  std::vector<std::unique_ptr<Cache>> caches_;  // by frame id; null: no transform of it as child
  std::vector<std::string> names_;              // by frame id; 0 is tf2's "NO_PARENT"
  std::unordered_map<std::string, std::uint32_t> ids_;
};

}  // namespace subt_scoring

#endif  // SUBT_SCORING_TF_BUFFER_H
