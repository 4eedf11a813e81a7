// The offline TF buffer (tf_buffer.h): tf2 0.7.6's BufferCore, TimeCache and StaticCache
// rules, with the same arithmetic in the same order (so the same bits), and its
// messages. Where tf2's behaviour is odd it is kept, and said so here.
#include <subt_scoring/tf_buffer.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <sstream>
#include <utility>

namespace subt_scoring
{

// ------------------------------------------------------------------------------ time

namespace
{

const std::uint64_t kUint32Max = std::numeric_limits<std::uint32_t>::max();
// ros::TIME_MAX: tf2's "no latest time yet" in the latest-common-time walk
const std::uint64_t kTimeMax = kUint32Max * kNsPerSecond + (kNsPerSecond - 1);
// BufferCore::MAX_GRAPH_DEPTH: a deeper chain is taken for a loop
const std::uint32_t kMaxGraphDepth = 1000;

// ros::Duration::fromNSec: throws beyond int32 seconds
std::int64_t checkedDuration(std::int64_t ns)
{
  const std::int64_t sec = ns / static_cast<std::int64_t>(kNsPerSecond);  // truncated, as ros does
  if (sec < std::numeric_limits<std::int32_t>::min() || sec > std::numeric_limits<std::int32_t>::max())
    throw std::runtime_error("Duration is out of dual 32-bit range");
  return ns;
}

// ros::Time - ros::Time
std::int64_t difference(std::uint64_t a, std::uint64_t b)
{
  return checkedDuration(static_cast<std::int64_t>(a - b));
}

// ros::Time + ros::Duration: throws outside uint32 seconds
std::uint64_t addDuration(std::uint64_t t, std::int64_t d)
{
  const std::int64_t sum = static_cast<std::int64_t>(t) + d;
  if (sum < 0 || static_cast<std::uint64_t>(sum) / kNsPerSecond > kUint32Max)
    throw std::runtime_error("Time is out of dual 32-bit range");
  return static_cast<std::uint64_t>(sum);
}

}  // namespace

std::uint64_t stampFromSec(double t)
{
  const std::int64_t sec64 = static_cast<std::int64_t>(std::floor(t));
  if (sec64 < 0 || sec64 > static_cast<std::int64_t>(kUint32Max))
    throw std::runtime_error("Time is out of dual 32-bit range");
  std::uint32_t sec = static_cast<std::uint32_t>(sec64);
  // boost::math::round in ros: half away from zero, as std::round
  std::uint32_t nsec = static_cast<std::uint32_t>(std::round((t - sec) * 1e9));
  sec += nsec / 1000000000u;  // (wraps at the top of the range, as ros's does)
  nsec %= 1000000000u;
  return static_cast<std::uint64_t>(sec) * kNsPerSecond + nsec;
}

std::uint64_t tf2StampNs(std::uint32_t sec, std::uint32_t nsec)
{
  return stampFromSec(static_cast<double>(sec) + static_cast<double>(nsec) / 1e9);
}

double stampToSec(std::uint64_t stamp_ns)
{
  return static_cast<double>(stamp_ns / kNsPerSecond) + 1e-9 * static_cast<double>(stamp_ns % kNsPerSecond);
}

std::int64_t durationFromSec(double d)
{
  const std::int64_t sec64 = static_cast<std::int64_t>(std::floor(d));
  if (sec64 < std::numeric_limits<std::int32_t>::min() || sec64 > std::numeric_limits<std::int32_t>::max())
    throw std::runtime_error("Duration is out of dual 32-bit range");
  std::int32_t sec = static_cast<std::int32_t>(sec64);
  std::int32_t nsec = static_cast<std::int32_t>(std::round((d - sec) * 1e9));
  sec += nsec / 1000000000;
  nsec %= 1000000000;
  return static_cast<std::int64_t>(sec) * static_cast<std::int64_t>(kNsPerSecond) + nsec;
}

double durationToSec(std::int64_t duration_ns)
{
  // ros::Duration's normalized form: whole seconds rounded down, nanoseconds in [0, 1e9)
  const std::int64_t ns_per_s = static_cast<std::int64_t>(kNsPerSecond);
  std::int64_t sec = duration_ns / ns_per_s, nsec = duration_ns % ns_per_s;
  if (nsec < 0)
  {
    nsec += ns_per_s;
    --sec;
  }
  return static_cast<double>(sec) + 1e-9 * static_cast<double>(nsec);
}

// -------------------------------------------------------------------------- rotations

namespace
{

// tf2::Quaternion and tf2::Vector3's operations that lookups use, term for term.
struct Quat
{
  double x, y, z, w;
};
struct Vec
{
  double x, y, z;
};

Quat operator*(const Quat& a, const Quat& b)
{
  return {a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y, a.w * b.y + a.y * b.w + a.z * b.x - a.x * b.z,
          a.w * b.z + a.z * b.w + a.x * b.y - a.y * b.x, a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z};
}

Quat inverse(const Quat& q)
{
  return {-q.x, -q.y, -q.z, q.w};
}

double dot(const Quat& a, const Quat& b)
{
  return a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w;
}

Vec operator+(const Vec& a, const Vec& b)
{
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}

Vec operator-(const Vec& v)
{
  return {-v.x, -v.y, -v.z};
}

// r v r^-1, as tf2's quatRotate: the quaternion-vector product, then the product with
// the inverse
Vec rotate(const Quat& r, const Vec& v)
{
  const Quat p{r.w * v.x + r.y * v.z - r.z * v.y, r.w * v.y + r.z * v.x - r.x * v.z,
               r.w * v.z + r.x * v.y - r.y * v.x, -r.x * v.x - r.y * v.y - r.z * v.z};
  const Quat out = p * inverse(r);
  return {out.x, out.y, out.z};
}

// tf2Acos: clamped to [-1, 1]
double clampedAcos(double x)
{
  if (x < -1.0)
    x = -1.0;
  if (x > 1.0)
    x = 1.0;
  return std::acos(x);
}

// tf2's Quaternion::slerp: the angle along the shortest path (the quaternions' norms
// divided out), then the two weights; a zero angle gives `a` itself
Quat slerp(const Quat& a, const Quat& b, double t)
{
  const double s = std::sqrt(dot(a, a) * dot(b, b));
  const Quat minus_b{-b.x, -b.y, -b.z, -b.w};
  const double angle = dot(a, b) < 0 ? clampedAcos(dot(a, minus_b) / s) * 2.0 : clampedAcos(dot(a, b) / s) * 2.0;
  const double theta = angle / 2.0;
  if (theta == 0.0)
    return a;
  const double d = 1.0 / std::sin(theta);
  const double s0 = std::sin((1.0 - t) * theta);
  const double s1 = std::sin(t * theta);
  const Quat& c = dot(a, b) < 0 ? minus_b : b;
  return {(a.x * s0 + c.x * s1) * d, (a.y * s0 + c.y * s1) * d, (a.z * s0 + c.z * s1) * d,
          (a.w * s0 + c.w * s1) * d};
}

}  // namespace

// ------------------------------------------------------------------------ the caches

struct TfBuffer::Sample
{
  std::uint64_t stamp;
  std::uint32_t parent;  // frame id
  Vec translation;
  Quat rotation;
};

namespace
{

// cache.cpp's three extrapolation messages, in buffers of tf2's sizes (the first's
// 116 bytes cut its last letter off when both stamps have 10-digit seconds: kept)
std::string oneSampleError(std::uint64_t t0, std::uint64_t t1)
{
  char str[116];
  std::snprintf(str, sizeof(str), "Lookup would require extrapolation at time %.09f, but only time %.09f is in the buffer",
                stampToSec(t0), stampToSec(t1));
  return str;
}

// `time` after the latest sample (`future`) or before the earliest, `end`
std::string outsideError(bool future, std::uint64_t time, std::uint64_t end)
{
  char str[163];
  std::snprintf(str, sizeof(str),
                "Lookup would require extrapolation %.09fs into the %s.  Requested time %.09f but the %s data is at "
                "time %.09f",
                durationToSec(future ? difference(time, end) : difference(end, time)), future ? "future" : "past",
                stampToSec(time), future ? "latest" : "earliest", stampToSec(end));
  return str;
}

}  // namespace

// One child frame's samples: tf2's TimeCache (timed) or StaticCache (static).
class TfBuffer::Cache
{
public:
  Cache(bool is_static, std::int64_t cache_time_ns) : static_(is_static), cache_time_ns_(cache_time_ns)
  {
  }

  Insert insert(const Sample& sample)
  {
    if (static_)
    {
      samples_.assign(1, sample);
      return kTaken;
    }
    if (!samples_.empty() && samples_.back().stamp > addDuration(sample.stamp, cache_time_ns_))
      return kOld;
    if (samples_.empty() || sample.stamp > samples_.back().stamp)
      samples_.push_back(sample);
    else
    {
      const auto at = std::lower_bound(samples_.begin(), samples_.end(), sample.stamp,
                                       [](const Sample& s, std::uint64_t t) { return s.stamp < t; });
      if (at->stamp == sample.stamp)
        return kRepeated;
      samples_.insert(at, sample);
    }
    // forget what is older than the cache time behind the newest
    const std::uint64_t latest = samples_.back().stamp;
    while (!samples_.empty() && addDuration(samples_.front().stamp, cache_time_ns_) < latest)
      samples_.pop_front();
    return kTaken;
  }

  // TimeCache::findClosest: 0 (why in *error), 1 (`one`) or 2 samples around `time`
  // (`one` the older, `two` the newer)
  int closest(std::uint64_t time, const Sample** one, const Sample** two, std::string* error) const
  {
    if (samples_.empty())
      return 0;
    if (time == 0)
    {
      *one = &samples_.back();
      return 1;
    }
    if (samples_.size() == 1)
    {
      if (samples_.front().stamp == time)
      {
        *one = &samples_.front();
        return 1;
      }
      if (error)
        *error = oneSampleError(time, samples_.front().stamp);
      return 0;
    }
    const std::uint64_t latest = samples_.back().stamp, earliest = samples_.front().stamp;
    if (time == latest)
    {
      *one = &samples_.back();
      return 1;
    }
    if (time == earliest)
    {
      *one = &samples_.front();
      return 1;
    }
    if (time > latest)
    {
      if (error)
        *error = outsideError(true, time, latest);
      return 0;
    }
    if (time < earliest)
    {
      if (error)
        *error = outsideError(false, time, earliest);
      return 0;
    }
    // earliest < time < latest: the newest sample at or before it, and the next
    const auto after = std::upper_bound(samples_.begin(), samples_.end(), time,
                                        [](std::uint64_t t, const Sample& s) { return t < s.stamp; });
    *two = &*after;
    *one = &*(after - 1);
    return 2;
  }

  // getData: the sample at `time`; false (why in *error) when there is none
  bool data(std::uint64_t time, Sample* out, std::string* error) const
  {
    if (static_)
    {
      *out = samples_.front();
      out->stamp = time;
      return true;
    }
    const Sample* one = nullptr;
    const Sample* two = nullptr;
    const int n = closest(time, &one, &two, error);
    if (n == 0)
      return false;
    if (n == 1 || one->parent != two->parent)
      *out = *one;  // (parents that differ: the older sample, as it is)
    else
      interpolate(*one, *two, time, out);
    return true;
  }

  // getParent: the parent at `time` (the older sample's), 0 (why in *error) when none
  std::uint32_t parent(std::uint64_t time, std::string* error) const
  {
    if (static_)
      return samples_.front().parent;
    const Sample* one = nullptr;
    const Sample* two = nullptr;
    return closest(time, &one, &two, error) == 0 ? 0 : one->parent;
  }

  // getLatestTimeAndParent: a static cache's time is 0
  std::pair<std::uint64_t, std::uint32_t> latestTimeAndParent() const
  {
    if (samples_.empty())
      return {0, 0};
    return {static_ ? 0 : samples_.back().stamp, samples_.back().parent};
  }

  std::uint64_t latestStamp() const
  {
    return static_ || samples_.empty() ? 0 : samples_.back().stamp;
  }

  void clear()
  {
    if (!static_)
      samples_.clear();
  }

private:
  static void interpolate(const Sample& one, const Sample& two, std::uint64_t time, Sample* out)
  {
    if (two.stamp == one.stamp)
    {
      *out = two;
      return;
    }
    const double ratio = durationToSec(difference(time, one.stamp)) / durationToSec(difference(two.stamp, one.stamp));
    const double s = 1.0 - ratio;
    out->translation = {s * one.translation.x + ratio * two.translation.x,
                        s * one.translation.y + ratio * two.translation.y,
                        s * one.translation.z + ratio * two.translation.z};
    out->rotation = slerp(one.rotation, two.rotation, ratio);
    out->stamp = time;
    out->parent = one.parent;
  }

  bool static_;
  std::int64_t cache_time_ns_;
  std::deque<Sample> samples_;  // by stamp, oldest first; a static cache: its one sample
};

// ------------------------------------------------------------------------ the buffer

TfBuffer::TfBuffer(double cache_time_s) : cache_time_ns_(durationFromSec(cache_time_s))
{
  names_.push_back("NO_PARENT");
  ids_["NO_PARENT"] = 0;
  caches_.emplace_back();
}

TfBuffer::~TfBuffer() = default;

std::uint32_t TfBuffer::frameNumber(const std::string& frame) const
{
  const auto it = ids_.find(frame);
  return it == ids_.end() ? 0 : it->second;
}

std::uint32_t TfBuffer::frameNumberOrInsert(const std::string& frame)
{
  const auto it = ids_.find(frame);
  if (it != ids_.end())
    return it->second;
  const std::uint32_t id = static_cast<std::uint32_t>(names_.size());
  names_.push_back(frame);
  caches_.emplace_back();
  ids_[frame] = id;
  return id;
}

const TfBuffer::Cache* TfBuffer::cacheOf(std::uint32_t id) const
{
  return id < caches_.size() ? caches_[id].get() : nullptr;
}

TfBuffer::Insert TfBuffer::setTransform(const std::string& parent_in, const std::string& child_in,
                                        std::uint64_t stamp_ns, const TfTransform& t, bool is_static)
{
  if (tfRefusesFrames(parent_in, child_in))
    return kRefusedFrames;
  if (tfRefusesValues(t))
    return kRefusedValues;
  // (tf2's order: the child's number and cache, then the parent's number)
  const std::uint32_t child = frameNumberOrInsert(tfFrameName(child_in));
  if (!caches_[child])
    caches_[child].reset(new Cache(is_static, cache_time_ns_));
  Cache* cache = caches_[child].get();
  Sample sample;
  sample.stamp = stamp_ns;
  sample.parent = frameNumberOrInsert(tfFrameName(parent_in));
  sample.translation = {t.translation[0], t.translation[1], t.translation[2]};
  sample.rotation = {t.rotation[0], t.rotation[1], t.rotation[2], t.rotation[3]};
  return cache->insert(sample);
}

bool TfBuffer::frameExists(const std::string& frame) const
{
  return ids_.count(frame) != 0;
}

void TfBuffer::clear()
{
  for (std::size_t id = 1; id < caches_.size(); ++id)
    if (caches_[id])
      caches_[id]->clear();
}

// ------------------------------------------------------------------------- lookups

namespace
{

enum WalkEnd
{
  kIdentity,
  kTargetParentOfSource,
  kSourceParentOfTarget,
  kFullPath,
};

}  // namespace

std::string TfBuffer::connectivityError(std::uint32_t source, std::uint32_t target) const
{
  return "Could not find a connection between '" + names_[target] + "' and '" + names_[source] +
         "' because they are not part of the same tree.Tf has two or more unconnected trees.";
}

// tf2's loop message, with allFramesAsString's list of every frame and its latest parent
std::string TfBuffer::loopError() const
{
  std::ostringstream out;
  out << "The tf tree is invalid because it contains a loop." << std::endl;
  for (std::size_t id = 1; id < caches_.size(); ++id)
  {
    const Cache* cache = caches_[id].get();
    if (!cache)
      continue;
    Sample latest;
    const std::uint32_t parent = cache->data(0, &latest, nullptr) ? latest.parent : 0;
    out << "Frame " << names_[id] << " exists with parent " << names_[parent] << "." << std::endl;
  }
  out << std::endl;
  return out.str();
}

// BufferCore::walkToTopParent: from the source up to its root, then from the target
// up to the first frame of the source's path, `f` gathering each link's sample
template <typename Accumulator>
TfBuffer::Walk TfBuffer::walkToTopParent(Accumulator& f, std::uint64_t time, std::uint32_t target,
                                         std::uint32_t source, std::string* error) const
{
  if (source == target)
  {
    f.finalize(kIdentity, time);
    return kNoError;
  }
  if (time == 0)
  {
    const Walk latest = latestCommonTime(target, source, &time, error);
    if (latest != kNoError)
      return latest;
  }

  std::uint32_t frame = source, top_parent = frame, depth = 0;
  std::string extrapolation_error;
  bool extrapolation_might_have_occurred = false;
  while (frame != 0)
  {
    const Cache* cache = cacheOf(frame);
    if (!cache)
    {
      top_parent = frame;  // the root
      break;
    }
    const std::uint32_t parent = f.gather(*cache, time, error ? &extrapolation_error : nullptr);
    if (parent == 0)
    {
      // (a path from the target may still meet this one below here)
      top_parent = frame;
      extrapolation_might_have_occurred = true;
      break;
    }
    if (frame == target)
    {
      f.finalize(kTargetParentOfSource, time);
      return kNoError;
    }
    f.accum(true);
    top_parent = frame;
    frame = parent;
    if (++depth > kMaxGraphDepth)
    {
      if (error)
        *error = loopError();
      return kLookupError;
    }
  }

  frame = target;
  depth = 0;
  char str[1000];  // (tf2's buffer: a longer message is cut)
  while (frame != top_parent)
  {
    const Cache* cache = cacheOf(frame);
    if (!cache)
      break;
    const std::uint32_t parent = f.gather(*cache, time, error);
    if (parent == 0)
    {
      if (error)
      {
        std::snprintf(str, sizeof(str), "%s, when looking up transform from frame [%s] to frame [%s]", error->c_str(),
                      names_[source].c_str(), names_[target].c_str());
        *error = str;
      }
      return kExtrapolationError;
    }
    if (frame == source)
    {
      f.finalize(kSourceParentOfTarget, time);
      return kNoError;
    }
    f.accum(false);
    frame = parent;
    if (++depth > kMaxGraphDepth)
    {
      if (error)
        *error = loopError();
      return kLookupError;
    }
  }

  if (frame != top_parent)
  {
    if (extrapolation_might_have_occurred)
    {
      if (error)
      {
        std::snprintf(str, sizeof(str), "%s, when looking up transform from frame [%s] to frame [%s]",
                      extrapolation_error.c_str(), names_[source].c_str(), names_[target].c_str());
        *error = str;
      }
      return kExtrapolationError;
    }
    if (error)
      *error = connectivityError(source, target);
    return kConnectivityError;
  }
  f.finalize(kFullPath, time);
  return kNoError;
}

// BufferCore::getLatestCommonTime: the oldest of the newest stamps of the links from
// source and target to their common parent (static links not counted; 0 if all are)
TfBuffer::Walk TfBuffer::latestCommonTime(std::uint32_t target, std::uint32_t source, std::uint64_t* time,
                                          std::string* error) const
{
  if (source == 0 || target == 0)
    return kLookupError;
  if (source == target)
  {
    const Cache* cache = cacheOf(source);
    *time = cache ? cache->latestStamp() : 0;
    return kNoError;
  }

  std::vector<std::pair<std::uint64_t, std::uint32_t>> source_path;  // (latest stamp, parent) up from the source
  std::uint32_t frame = source, depth = 0;
  std::uint64_t common = kTimeMax;
  while (frame != 0)
  {
    const Cache* cache = cacheOf(frame);
    if (!cache)
      break;
    const auto latest = cache->latestTimeAndParent();
    if (latest.second == 0)
      break;
    if (latest.first != 0)
      common = std::min(latest.first, common);
    source_path.push_back(latest);
    frame = latest.second;
    if (frame == target)
    {
      *time = common == kTimeMax ? 0 : common;
      return kNoError;
    }
    if (++depth > kMaxGraphDepth)
    {
      if (error)
        *error = loopError();
      return kLookupError;
    }
  }

  frame = target;
  depth = 0;
  common = kTimeMax;
  std::uint32_t common_parent = 0;
  while (true)
  {
    const Cache* cache = cacheOf(frame);
    if (!cache)
      break;
    const auto latest = cache->latestTimeAndParent();
    if (latest.second == 0)
      break;
    if (latest.first != 0)
      common = std::min(latest.first, common);
    const auto met = std::find_if(source_path.begin(), source_path.end(),
                                  [&](const std::pair<std::uint64_t, std::uint32_t>& p) { return p.second == latest.second; });
    if (met != source_path.end())
    {
      common_parent = met->second;
      break;
    }
    frame = latest.second;
    if (frame == source)
    {
      *time = common == kTimeMax ? 0 : common;
      return kNoError;
    }
    if (++depth > kMaxGraphDepth)
    {
      if (error)
        *error = loopError();
      return kLookupError;
    }
  }
  if (common_parent == 0)
  {
    if (error)
      *error = connectivityError(source, target);
    return kConnectivityError;
  }
  for (const auto& link : source_path)
  {
    if (link.first != 0)
      common = std::min(common, link.first);
    if (link.second == common_parent)
      break;
  }
  *time = common == kTimeMax ? 0 : common;
  return kNoError;
}

namespace
{

// canTransform's walk: the parents only
struct ParentWalk
{
  std::uint32_t gather(const TfBuffer::Cache& cache, std::uint64_t time, std::string* error)
  {
    return cache.parent(time, error);
  }
  void accum(bool)
  {
  }
  void finalize(WalkEnd, std::uint64_t)
  {
  }
};

// lookupTransform's walk: tf2's TransformAccum
struct TransformWalk
{
  std::uint32_t gather(const TfBuffer::Cache& cache, std::uint64_t t, std::string* error)
  {
    return cache.data(t, &sample, error) ? sample.parent : 0;
  }

  void accum(bool from_source)
  {
    Vec& v = from_source ? source_to_top_vec : target_to_top_vec;
    Quat& q = from_source ? source_to_top_quat : target_to_top_quat;
    v = rotate(sample.rotation, v) + sample.translation;
    q = sample.rotation * q;
  }

  void finalize(WalkEnd end, std::uint64_t t)
  {
    switch (end)
    {
      case kIdentity:
        break;
      case kTargetParentOfSource:
        result_vec = source_to_top_vec;
        result_quat = source_to_top_quat;
        break;
      case kSourceParentOfTarget:
        result_quat = inverse(target_to_top_quat);
        result_vec = rotate(result_quat, -target_to_top_vec);
        break;
      case kFullPath:
      {
        const Quat inv_target_quat = inverse(target_to_top_quat);
        const Vec inv_target_vec = rotate(inv_target_quat, -target_to_top_vec);
        result_vec = rotate(inv_target_quat, source_to_top_vec) + inv_target_vec;
        result_quat = inv_target_quat * source_to_top_quat;
        break;
      }
    }
    time = t;
  }

  TfBuffer::Sample sample{};
  std::uint64_t time = 0;
  Quat source_to_top_quat{0.0, 0.0, 0.0, 1.0};
  Vec source_to_top_vec{0.0, 0.0, 0.0};
  Quat target_to_top_quat{0.0, 0.0, 0.0, 1.0};
  Vec target_to_top_vec{0.0, 0.0, 0.0};
  Quat result_quat{0.0, 0.0, 0.0, 1.0};
  Vec result_vec{0.0, 0.0, 0.0};
};

// BufferCore::warnFrameId: an id tf2's canTransform refuses without a message
bool badFrameId(const std::string& frame)
{
  return frame.empty() || frame[0] == '/';
}

}  // namespace

std::uint32_t TfBuffer::validFrame(const char* argument, const std::string& frame) const
{
  if (frame.empty())
    throw TfError(TfError::kInvalidArgument,
                  std::string("Invalid argument passed to ") + argument + " in tf2 frame_ids cannot be empty");
  if (frame[0] == '/')
    throw TfError(TfError::kInvalidArgument, "Invalid argument \"" + frame + "\" passed to " + argument +
                                                 " in tf2 frame_ids cannot start with a '/' like: ");
  const std::uint32_t id = frameNumber(frame);
  if (id == 0)
    throw TfError(TfError::kLookup, "\"" + frame + "\" passed to " + argument + " does not exist. ");
  return id;
}

bool TfBuffer::canTransform(const std::string& target, const std::string& source, std::uint64_t stamp_ns,
                            std::string* error) const
{
  if (target == source)
    return true;
  if (badFrameId(target) || badFrameId(source))
    return false;
  const std::uint32_t target_id = frameNumber(target), source_id = frameNumber(source);
  if (target_id == 0 || source_id == 0)
  {
    if (error)
    {
      if (target_id == 0)
        *error += "canTransform: target_frame " + target + " does not exist.";
      if (source_id == 0)
      {
        if (target_id == 0)
          *error += " ";
        *error += "canTransform: source_frame " + source + " does not exist.";
      }
    }
    return false;
  }
  if (target_id == source_id)
    return true;
  ParentWalk walk;
  return walkToTopParent(walk, stamp_ns, target_id, source_id, error) == kNoError;
}

TfTransform TfBuffer::lookupTransform(const std::string& target, const std::string& source, std::uint64_t stamp_ns,
                                      std::uint64_t* at) const
{
  TfTransform out;
  if (target == source)
  {
    // the identity, even of a frame that does not exist; at stamp 0 the frame's latest
    std::uint64_t stamp = stamp_ns;
    if (stamp_ns == 0)
    {
      const Cache* cache = cacheOf(frameNumber(target));
      stamp = cache ? cache->latestStamp() : 0;
    }
    if (at)
      *at = stamp;
    return out;
  }
  const std::uint32_t target_id = validFrame("lookupTransform argument target_frame", target);
  const std::uint32_t source_id = validFrame("lookupTransform argument source_frame", source);
  std::string error;
  TransformWalk walk;
  switch (walkToTopParent(walk, stamp_ns, target_id, source_id, &error))
  {
    case kNoError:
      break;
    case kConnectivityError:
      throw TfError(TfError::kConnectivity, error);
    case kExtrapolationError:
      throw TfError(TfError::kExtrapolation, error);
    case kLookupError:
      throw TfError(TfError::kLookup, error);
  }
  out.translation[0] = walk.result_vec.x;
  out.translation[1] = walk.result_vec.y;
  out.translation[2] = walk.result_vec.z;
  out.rotation[0] = walk.result_quat.x;
  out.rotation[1] = walk.result_quat.y;
  out.rotation[2] = walk.result_quat.z;
  out.rotation[3] = walk.result_quat.w;
  if (at)
    *at = walk.time;
  return out;
}

}  // namespace subt_scoring
