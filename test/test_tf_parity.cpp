// Parity of the core's TF buffer (cpp/include/subt_scoring/tf_buffer.h) with tf2 itself.
//
// Every test bag's /tf and /tf_static (the sample bags `make bags` writes under
// artifacts/, their fault variants, and the hard cases of test/make_tf_parity_bags.py
// under artifacts/tf_parity/) go into a tf2::BufferCore and into a TfBuffer the same
// way offline scoring fills its buffer: in record-time order, every stamp through
// double seconds as tf2_py passes it. The two must then agree on
// - every stamp conversion (ros::Time::fromSec against tf2StampNs), every insertion
//   (taken or refused; a throw from the 32-bit time range on both sides or neither) and
//   which frames exist;
// - every lookup, at many stamps (0, every kind of sample stamp, 1 ns to either side,
//   between samples, outside the data at both ends) between every pair of frames (and
//   frame ids with a leading slash, empty, unknown): canTransform's answer and error
//   text, and lookupTransform's transform (to 1e-12; counted where bit for bit) and
//   stamp, or its exception's kind and message;
// once with the cache time offline scoring uses (its span and a minute, 2 h at least)
// and once with 2 s, where pruning and tf2's TF_OLD_DATA refusal decide, and again
// after clear().
#include <gtest/gtest.h>

#include <console_bridge/console.h>
#include <ros/message_traits.h>
#include <ros/time.h>
#include <subt_scoring/bag_reader.h>
#include <subt_scoring/tf_buffer.h>
#include <subt_scoring/tf_message.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>

#include <glob.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

using subt_scoring::TfBuffer;
using subt_scoring::TfError;
using subt_scoring::TfTransform;

namespace
{

const std::uint64_t S = 1000000000ULL;

struct Record
{
  std::int64_t record_ns;
  bool is_static;
  subt_scoring::SerializedTransform t;
};

std::vector<std::string> testBags()
{
  std::vector<std::string> out;
  for (const char* pattern : { "/*.bag", "/faults/*.bag", "/tf_parity/*.bag" })
  {
    glob_t g;
    if (glob((std::string(SUBT_ARTIFACTS) + pattern).c_str(), 0, nullptr, &g) == 0)
      for (std::size_t i = 0; i < g.gl_pathc; ++i)
        out.push_back(g.gl_pathv[i]);
    globfree(&g);
  }
  return out;
}

// A bag's TF in the order offline scoring inserts it: by record time, ties in file order.
std::vector<Record> readTf(const std::string& path, std::int64_t* span_ns)
{
  subt_scoring::BagFile bag(path);
  *span_ns = bag.endNs() - bag.startNs();
  std::vector<Record> out;
  std::vector<subt_scoring::SerializedTransform> decoded;
  bag.forEachMessage({ "/tf", "/tf_static" }, [&](const subt_scoring::BagConnection& c, std::int64_t t,
                                                   const std::uint8_t* data, std::size_t size) {
    subt_scoring::decodeTfMessage(data, size, decoded);
    for (const auto& d : decoded)
      out.push_back(Record{ t, c.topic == "/tf_static", d });
  });
  std::stable_sort(out.begin(), out.end(),
                   [](const Record& a, const Record& b) { return a.record_ns < b.record_ns; });
  return out;
}

// What one lookup gave: a transform and its stamp, or an error of a kind with a message.
struct Outcome
{
  std::string kind;  // "" (a transform), "lookup", "connectivity", "extrapolation", "invalid", "runtime"
  std::string what;
  double v[7] = { 0, 0, 0, 0, 0, 0, 0 };
  std::uint64_t stamp = 0;
};

Outcome tf2Lookup(const tf2::BufferCore& core, const std::string& target, const std::string& source,
                  std::uint64_t t)
{
  Outcome out;
  try
  {
    const geometry_msgs::TransformStamped ts = core.lookupTransform(target, source, ros::Time().fromNSec(t));
    const auto& tr = ts.transform;
    const double v[7] = { tr.translation.x, tr.translation.y, tr.translation.z, tr.rotation.x,
                          tr.rotation.y,    tr.rotation.z,    tr.rotation.w };
    std::copy(v, v + 7, out.v);
    out.stamp = ts.header.stamp.toNSec();
  }
  catch (const tf2::LookupException& e)
  {
    out.kind = "lookup";
    out.what = e.what();
  }
  catch (const tf2::ConnectivityException& e)
  {
    out.kind = "connectivity";
    out.what = e.what();
  }
  catch (const tf2::ExtrapolationException& e)
  {
    out.kind = "extrapolation";
    out.what = e.what();
  }
  catch (const tf2::InvalidArgumentException& e)
  {
    out.kind = "invalid";
    out.what = e.what();
  }
  catch (const tf2::TransformException& e)
  {
    out.kind = "other tf2";
    out.what = e.what();
  }
  catch (const std::runtime_error& e)
  {
    out.kind = "runtime";
    out.what = e.what();
  }
  return out;
}

Outcome ourLookup(const TfBuffer& core, const std::string& target, const std::string& source, std::uint64_t t)
{
  Outcome out;
  try
  {
    const TfTransform tr = core.lookupTransform(target, source, t, &out.stamp);
    std::copy(tr.translation, tr.translation + 3, out.v);
    std::copy(tr.rotation, tr.rotation + 4, out.v + 3);
  }
  catch (const TfError& e)
  {
    static const char* const kinds[] = { "lookup", "connectivity", "extrapolation", "invalid" };
    out.kind = kinds[e.kind()];
    out.what = e.what();
  }
  catch (const std::runtime_error& e)
  {
    out.kind = "runtime";
    out.what = e.what();
  }
  return out;
}

// Equal to 1e-12 (NaN to NaN, an infinity to itself).
bool close(double a, double b)
{
  if (std::isnan(a) || std::isnan(b))
    return std::isnan(a) && std::isnan(b);
  if (std::isinf(a) || std::isinf(b))
    return a == b;
  return std::abs(a - b) <= 1e-12;
}

bool sameBits(double a, double b)
{
  return std::memcmp(&a, &b, sizeof a) == 0 || (std::isnan(a) && std::isnan(b));
}

// Both buffers of one bag, and the tally of their comparison.
class Parity
{
public:
  Parity(const std::string& bag, double cache_s) : bag_(bag), tf2_(ros::Duration(cache_s)), ours_(cache_s)
  {
  }

  void insert(const std::vector<Record>& records)
  {
    for (const Record& r : records)
    {
      const double seconds = static_cast<double>(r.t.sec) + static_cast<double>(r.t.nsec) / 1e9;
      bool ros_threw = false, ours_threw = false;
      ros::Time stamp;
      std::uint64_t our_stamp = 0;
      try
      {
        stamp = ros::Time().fromSec(seconds);
      }
      catch (const std::runtime_error&)
      {
        ros_threw = true;
      }
      try
      {
        our_stamp = subt_scoring::tf2StampNs(r.t.sec, r.t.nsec);
      }
      catch (const std::runtime_error&)
      {
        ours_threw = true;
      }
      if (ros_threw != ours_threw || (!ros_threw && stamp.toNSec() != our_stamp))
        fail("the stamp " + std::to_string(r.t.sec) + "." + std::to_string(r.t.nsec) + " converts differently");
      if (ros_threw || ours_threw)
      {
        ++stamp_throws_;
        continue;
      }
      geometry_msgs::TransformStamped ts;
      ts.header.stamp = stamp;
      ts.header.frame_id = r.t.parent;
      ts.child_frame_id = r.t.child;
      ts.transform.translation.x = r.t.translation[0];
      ts.transform.translation.y = r.t.translation[1];
      ts.transform.translation.z = r.t.translation[2];
      ts.transform.rotation.x = r.t.rotation[0];
      ts.transform.rotation.y = r.t.rotation[1];
      ts.transform.rotation.z = r.t.rotation[2];
      ts.transform.rotation.w = r.t.rotation[3];
      TfTransform tr;
      std::copy(r.t.translation, r.t.translation + 3, tr.translation);
      std::copy(r.t.rotation, r.t.rotation + 4, tr.rotation);
      std::string theirs = "runtime", mine = "runtime";
      try
      {
        theirs = tf2_.setTransform(ts, "parity", r.is_static) ? "taken" : "refused";
      }
      catch (const std::runtime_error&)
      {
      }
      try
      {
        mine = ours_.setTransform(r.t.parent, r.t.child, our_stamp, tr, r.is_static) == TfBuffer::kTaken ? "taken"
                                                                                                        : "refused";
      }
      catch (const std::runtime_error&)
      {
      }
      ++inserted_[theirs];
      if (theirs != mine)
        fail("the transform " + r.t.parent + " -> " + r.t.child + " at " + std::to_string(our_stamp) + " is " + theirs +
             " by tf2, " + mine + " here");
      names_.insert(r.t.parent);
      names_.insert(r.t.child);
      frames_.insert(subt_scoring::tfFrameName(r.t.parent));
      frames_.insert(subt_scoring::tfFrameName(r.t.child));
      if (theirs == "taken" && !r.is_static)
        stamps_[subt_scoring::tfFrameName(r.t.child)].insert(our_stamp);
    }
  }

  // The stamps to look up at: 0, 1 ns, the first and last stamps of every child and
  // some between (each exactly, 1 ns to either side, halfway to the next), a second
  // outside the data at either end, the top of the range.
  std::vector<std::uint64_t> lookupStamps(std::size_t per_child) const
  {
    std::set<std::uint64_t> out = { 0, 1, S * 4294967295ULL + 999999999ULL };
    for (const auto& kv : stamps_)
    {
      const std::vector<std::uint64_t> s(kv.second.begin(), kv.second.end());
      const std::size_t step = std::max<std::size_t>(1, s.size() / per_child);
      for (std::size_t i = 0; i < s.size(); i += step)
      {
        for (const std::uint64_t d : std::initializer_list<std::uint64_t>{ 0, 1 })
        {
          out.insert(s[i] + d);
          if (s[i] >= d)
            out.insert(s[i] - d);
        }
        if (i + 1 < s.size())
          out.insert(s[i] + (s[i + 1] - s[i]) / 2);
      }
      for (const std::uint64_t t : { s.front(), s.back() })
        for (const std::uint64_t d : std::initializer_list<std::uint64_t>{ 0, 1, S })
        {
          out.insert(t + d);
          if (t >= d)
            out.insert(t - d);
        }
    }
    return std::vector<std::uint64_t>(out.begin(), out.end());
  }

  // Every frame id to look up with: the frames as tf2 stores them, a few as written in
  // the bag (leading slashes), one with a slash added, an empty one, an unknown one.
  std::vector<std::string> lookupFrames(std::size_t max_frames) const
  {
    std::vector<std::string> out(frames_.begin(), frames_.end());
    if (out.size() > max_frames)
    {
      // (a deep chain: its ends and middle, and every other frame)
      std::vector<std::string> kept;
      for (const std::string& f : out)
        if (f.compare(0, 5, "chain") != 0 || f == "chain0" || f == "chain500" || f == "chain1003" ||
            f == "chain3")
          kept.push_back(f);
      out.swap(kept);
    }
    for (const std::string& n : names_)
      if (!n.empty() && n[0] == '/')
        out.push_back(n);
    if (!frames_.empty())
      out.push_back("/" + *frames_.begin());
    out.push_back("");
    out.push_back("never_published");
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
  }

  void compareFrames()
  {
    std::set<std::string> all(names_);
    all.insert(frames_.begin(), frames_.end());
    all.insert({ "", "NO_PARENT", "never_published" });
    for (const std::string& f : all)
      if (tf2_._frameExists(f) != ours_.frameExists(f))
        fail("frameExists(\"" + f + "\") differs");
  }

  void compareLookups(const std::vector<std::string>& frames, const std::vector<std::uint64_t>& stamps)
  {
    for (const std::string& target : frames)
      for (const std::string& source : frames)
        for (const std::uint64_t t : stamps)
          compare(target, source, t);
  }

  void clear()
  {
    tf2_.clear();
    ours_.clear();
  }

  void report(const std::string& what) const
  {
    std::cout << bag_ << " (" << what << "): inserted";
    for (const auto& kv : inserted_)
      std::cout << " " << kv.second << " " << kv.first;
    std::cout << ", " << stamp_throws_ << " stamps out of range; " << lookups_ << " lookups: " << found_
              << " transforms (" << bitwise_ << " bit for bit), errors";
    for (const auto& kv : errors_)
      std::cout << " " << kv.second << " " << kv.first;
    std::cout << "; " << failures_ << " differences" << std::endl;
  }

  std::size_t children() const
  {
    return std::max<std::size_t>(1, stamps_.size());
  }

  long long failures() const
  {
    return failures_;
  }

private:
  void compare(const std::string& target, const std::string& source, std::uint64_t t)
  {
    ++lookups_;
    std::string e1, e2;
    bool c1 = false, c2 = false;
    std::string can_threw1, can_threw2;
    try
    {
      c1 = tf2_.canTransform(target, source, ros::Time().fromNSec(t), &e1);
    }
    catch (const std::runtime_error& e)
    {
      can_threw1 = e.what();
    }
    try
    {
      c2 = ours_.canTransform(target, source, t, &e2);
    }
    catch (const std::runtime_error& e)
    {
      can_threw2 = e.what();
    }
    const std::string where = "(\"" + target + "\", \"" + source + "\", " + std::to_string(t) + ")";
    if (c1 != c2 || e1 != e2 || can_threw1 != can_threw2)
      fail("canTransform" + where + ": tf2 " + (c1 ? "true" : "false") + " \"" + e1 + can_threw1 + "\", ours " +
           (c2 ? "true" : "false") + " \"" + e2 + can_threw2 + "\"");
    const Outcome a = tf2Lookup(tf2_, target, source, t);
    const Outcome b = ourLookup(ours_, target, source, t);
    if (a.kind != b.kind || a.what != b.what)
    {
      fail("lookupTransform" + where + ": tf2 " + (a.kind.empty() ? "a transform" : a.kind + " \"" + a.what + "\"") +
           ", ours " + (b.kind.empty() ? "a transform" : b.kind + " \"" + b.what + "\""));
      return;
    }
    if (!a.kind.empty())
    {
      ++errors_[a.kind];
      return;
    }
    ++found_;
    bool bits = a.stamp == b.stamp;
    for (int i = 0; i < 7; ++i)
    {
      if (!close(a.v[i], b.v[i]))
      {
        std::ostringstream msg;
        msg.precision(17);
        msg << "lookupTransform" << where << ": value " << i << " is " << a.v[i] << " by tf2, " << b.v[i] << " here";
        fail(msg.str());
      }
      bits = bits && sameBits(a.v[i], b.v[i]);
    }
    if (a.stamp != b.stamp)
      fail("lookupTransform" + where + ": stamp " + std::to_string(a.stamp) + " by tf2, " + std::to_string(b.stamp) +
           " here");
    bitwise_ += bits;
  }

  void fail(const std::string& what)
  {
    if (++failures_ <= 20)
      ADD_FAILURE() << bag_ << ": " << what;
  }

  std::string bag_;
  tf2::BufferCore tf2_;
  TfBuffer ours_;
  std::set<std::string> names_;   // frame ids as written
  std::set<std::string> frames_;  // as tf2 stores them
  std::map<std::string, std::set<std::uint64_t>> stamps_;  // child -> stamps of its dynamic samples taken
  std::map<std::string, long long> inserted_, errors_;
  long long stamp_throws_ = 0, lookups_ = 0, found_ = 0, bitwise_ = 0, failures_ = 0;
};

}  // namespace

TEST(TfParity, MessageTypeIsTf2s)
{
  EXPECT_EQ(std::string(subt_scoring::kTfMessageMd5), ros::message_traits::MD5Sum<tf2_msgs::TFMessage>::value());
}

TEST(TfParity, StampConversionIsRosTimes)
{
  std::mt19937_64 rng(27);
  std::uniform_int_distribution<std::uint32_t> sec(0, 4294967295u), nsec(0, 1999999999u);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> stamps = {
    { 0, 0 }, { 0, 1 }, { 0, 999999999 }, { 1818, 319999999 }, { 1566248111, 460000000 },
    { 4294967295u, 0 }, { 4294967295u, 999999999 }, { 4294967294u, 999999999 }
  };
  for (int i = 0; i < 200000; ++i)
    stamps.emplace_back(sec(rng), nsec(rng) % (i % 2 ? 1000000000u : 2000000000u));
  for (const auto& s : stamps)
  {
    const double seconds = static_cast<double>(s.first) + static_cast<double>(s.second) / 1e9;
    std::string theirs, ours;
    try
    {
      theirs = std::to_string(ros::Time().fromSec(seconds).toNSec());
    }
    catch (const std::runtime_error& e)
    {
      theirs = e.what();
    }
    try
    {
      ours = std::to_string(subt_scoring::tf2StampNs(s.first, s.second));
    }
    catch (const std::runtime_error& e)
    {
      ours = e.what();
    }
    ASSERT_EQ(theirs, ours) << s.first << "." << s.second;
    if (theirs[0] != 'T')
      ASSERT_EQ(ros::Time().fromNSec(std::stoull(ours)).toSec(), subt_scoring::stampToSec(std::stoull(ours)));
  }
  for (const double d : { 0.0, 1.0, 2.0, 60.5, 7200.0, 1e9, 1234.000000001, 2147483647.0 })
    EXPECT_EQ(ros::Duration(d).toNSec(), subt_scoring::durationFromSec(d)) << d;
}

TEST(TfParity, EveryTestBag)
{
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);  // tf2's refusals are expected
  const std::vector<std::string> bags = testBags();
  ASSERT_FALSE(bags.empty()) << "no bag under " << SUBT_ARTIFACTS << ": make bags first";
  bool hard_cases = false;
  for (const std::string& path : bags)
  {
    hard_cases = hard_cases || path.find("/tf_parity/") != std::string::npos;
    std::int64_t span_ns = 0;
    const std::vector<Record> records = readTf(path, &span_ns);
    // offline scoring's cache time (tf_source.read_bags), and a short one
    const double scoring_cache = std::min(std::max(7200.0, span_ns / 1e9 + 60.0), 1e9);
    for (const double cache_s : { scoring_cache, 2.0 })
    {
      Parity parity(path, cache_s);
      parity.insert(records);
      parity.compareFrames();
      const std::vector<std::string> frames = parity.lookupFrames(40);
      // some 100000 lookups, whatever the bag (about five stamps per sample picked)
      const std::size_t stamps = std::max<std::size_t>(50, 100000 / (frames.size() * frames.size()));
      parity.compareLookups(frames, parity.lookupStamps(std::max<std::size_t>(2, stamps / 5 / parity.children())));
      parity.report("cache " + std::to_string(cache_s) + " s");
      EXPECT_EQ(parity.failures(), 0) << path;
      parity.clear();
      parity.compareLookups(frames, parity.lookupStamps(2));
      EXPECT_EQ(parity.failures(), 0) << path << " after clear()";
    }
  }
  EXPECT_TRUE(hard_cases) << "no bag of test/make_tf_parity_bags.py under " << SUBT_ARTIFACTS << "/tf_parity";
}

int main(int argc, char** argv)
{
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
