// subt_scoring._bag_tf: a tf2 buffer filled straight from bags, in C++, for offline scoring.
//
// `subt_score score` reads a run's /tf and /tf_static into a tf2::BufferCore and
// looks transforms up at the report stamps. Doing the bag read (bag_reader.h, which
// checks every offset, so a damaged bag is an error, not a crash), the decoding and
// the tf2 insertion here, rather than record by record in Python, is what makes
// offline scoring of a long run take seconds. Messages go into tf2 in record-time
// order, as rosbag plays them (a stable sort: ties keep the order of the file).
//
//   bag_info(path) -> dict: topics, tf_messages, static_messages, start_ns, end_ns
//   BagTf(cache_time_s)
//     .add_bag(path, strip_frames, progress=None, progress_offset=0, progress_total=0,
//              keep_earlier=False) -> dict
//         messages, transforms, stripped, repeated, first_ns, last_ns (record times; -1 if
//         none); keep_earlier: a transform whose child frame an earlier bag gave a parent
//         is left out (counted in `repeated`): a recording repeats the run's own TF
//     .add_static_identity(parent, child, authority)
//     .has_frame(frame) -> bool
//     .edges() -> [(parent, child, is_static, numpy int64 stamps_ns)], for TF-gap checks
//     .lookup(target, source, stamp_ns) -> ((x, y, z, qx, qy, qz, qw), "") or (None, reason)
//     .matrix(target, source, stamp_ns) -> (numpy (4, 4), "") or (None, reason)
//   BagTfError (subclass of ValueError): a record that is not a TFMessage, a bag rosbag
//     cannot read; its message is "what was expected\nwhat was found", naming the topic
//     and the record time.
//
// The scoring node uses tf2 through tf2_py, which converts every stamp (of a transform
// set and of a lookup) to double seconds (rospy's to_sec) and back with
// ros::Time::fromSec. The same round trip is made here, so the buffer holds the
// node's very stamps and a lookup returns the node's very numbers.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <geometry_msgs/TransformStamped.h>
#include <ros/message_traits.h>
#include <ros/time.h>
#include <subt_scoring/bag_reader.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <unordered_map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace py = pybind11;

namespace
{

const char* const kTf = "/tf";
const char* const kTfStatic = "/tf_static";

// Bytes of a damaged bag, fit for a Python str: anything but printable ASCII
// and newlines is '?'.
std::string printable(const std::string& s)
{
  std::string out(s);
  for (char& c : out)
    if ((c < 0x20 && c != '\n') || c > 0x7e)
      c = '?';
  return out;
}

struct BagTfError : std::runtime_error
{
  explicit BagTfError(const std::string& what) : std::runtime_error(printable(what))
  {
  }
};

// rospy.Time.to_sec() followed by ros::Time::fromSec, as tf2_py does it.
ros::Time viaSeconds(std::uint32_t sec, std::uint32_t nsec)
{
  const double s = static_cast<double>(sec) + static_cast<double>(nsec) / 1e9;
  return ros::Time().fromSec(s);
}

ros::Time viaSeconds(std::int64_t stamp_ns)
{
  if (stamp_ns < 0)
    throw py::value_error("a negative stamp");
  return viaSeconds(static_cast<std::uint32_t>(stamp_ns / 1000000000),
                    static_cast<std::uint32_t>(stamp_ns % 1000000000));
}

std::string lstripSlash(const std::string& frame)
{
  std::size_t i = 0;
  while (i < frame.size() && frame[i] == '/')
    ++i;
  return frame.substr(i);
}

std::string stampText(const ros::Time& t)
{
  std::ostringstream out;
  out << t.sec << '.';
  out.width(9);
  out.fill('0');
  out << t.nsec;
  return out.str();
}

std::string strip(const std::string& s)
{
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos)
    return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// What open_bag needs to know of a bag, from its index alone: the TF message counts,
// the time span, the topics. Errors: "what was expected\nwhat was found".
py::dict bagInfo(const std::string& path)
{
  try
  {
    subt_scoring::BagFile bag(path);
    std::set<std::string> topics;
    for (const auto& c : bag.connections())
      topics.insert(printable(c.topic));
    py::dict out;
    out["topics"] = std::vector<std::string>(topics.begin(), topics.end());
    out["tf_messages"] = bag.messageCount(kTf);
    out["static_messages"] = bag.messageCount(kTfStatic);
    out["start_ns"] = bag.startNs();
    out["end_ns"] = bag.endNs();
    return out;
  }
  catch (const subt_scoring::BagFormatError& e)
  {
    throw BagTfError(e.what());
  }
  catch (const std::runtime_error& e)
  {
    throw BagTfError(std::string("a readable file\n") + e.what());
  }
}

class BagTf
{
public:
  explicit BagTf(double cache_time_s) : core_(ros::Duration(cache_time_s))
  {
  }

  py::dict addBag(const std::string& path, const std::vector<std::string>& strip_frames,
                  py::object progress, long long progress_offset, long long progress_total,
                  bool keep_earlier)
  {
    const std::set<std::uint32_t> earlier_children = children_;
    std::set<std::string> drop;
    for (const auto& f : strip_frames)
      drop.insert(lstripSlash(f));
    const std::string authority = path.substr(path.find_last_of('/') + 1);
    const std::string md5 = ros::message_traits::MD5Sum<tf2_msgs::TFMessage>::value();

    // Decoded first, frames interned (and the strip rule decided once per frame), then
    // put into tf2 in record-time order.
    std::vector<signed char> dropped;  // per frame id: -1 not decided yet, 0 kept, 1 stripped
    auto is_dropped = [&](std::uint32_t id) {
      if (id >= dropped.size())
        dropped.resize(names_.size(), -1);
      if (dropped[id] < 0)
        dropped[id] = drop.count(lstripSlash(names_[id])) ? 1 : 0;
      return dropped[id] == 1;
    };
    struct Entry
    {
      std::int64_t record_ns;
      std::uint32_t sec, nsec;
      std::uint32_t parent, child;
      bool is_static;
      double v[7];
    };
    std::vector<Entry> entries;
    long long messages = 0, stripped = 0, repeated = 0;
    std::int64_t first_ns = -1, last_ns = -1;
    try
    {
      subt_scoring::BagFile bag(path);
      std::vector<subt_scoring::SerializedTransform> decoded;
      bag.forEachMessage({kTf, kTfStatic}, [&](const subt_scoring::BagConnection& c, std::int64_t t,
                                               const std::uint8_t* data, std::size_t size) {
        if (c.md5sum != md5)
          throw BagTfError("tf2_msgs/TFMessage messages on " + c.topic + "\ngot " +
                           (c.type.empty() ? std::string("another type") : c.type));
        try
        {
          subt_scoring::decodeTfMessage(data, size, decoded);
        }
        catch (const std::runtime_error& e)
        {
          throw BagTfError("a serialized tf2_msgs/TFMessage\nthe " + c.topic + " message at t=" +
                           stampText(ros::Time().fromNSec(t)) + " is not one (" + e.what() + ")");
        }
        first_ns = first_ns < 0 ? t : std::min(first_ns, t);
        last_ns = std::max(last_ns, t);
        ++messages;
        for (const auto& d : decoded)
        {
          const std::uint32_t parent = intern(d.parent), child = intern(d.child);
          if (is_dropped(parent) || is_dropped(child))
          {
            ++stripped;
            continue;
          }
          if (keep_earlier && earlier_children.count(child))
          {
            ++repeated;
            continue;
          }
          Entry e{t, d.sec, d.nsec, parent, child, c.topic == kTfStatic, {}};
          std::copy(d.translation, d.translation + 3, e.v);
          std::copy(d.rotation, d.rotation + 4, e.v + 3);
          entries.push_back(e);
        }
        if (!progress.is_none() && messages % 4096 == 0)
          progress(progress_offset + messages, progress_total, path);
      });
    }
    catch (const subt_scoring::BagFormatError& e)
    {
      throw BagTfError(e.what());
    }
    catch (const BagTfError&)
    {
      throw;
    }
    catch (const py::error_already_set&)  // from the progress callback
    {
      throw;
    }
    catch (const std::runtime_error& e)
    {
      throw BagTfError(std::string("a readable file\n") + e.what());
    }
    std::stable_sort(entries.begin(), entries.end(),
                     [](const Entry& a, const Entry& b) { return a.record_ns < b.record_ns; });
    geometry_msgs::TransformStamped ts;
    for (const Entry& e : entries)
    {
      ts.header.stamp = viaSeconds(e.sec, e.nsec);
      ts.header.frame_id = names_[e.parent];
      ts.child_frame_id = names_[e.child];
      ts.transform.translation.x = e.v[0];
      ts.transform.translation.y = e.v[1];
      ts.transform.translation.z = e.v[2];
      ts.transform.rotation.x = e.v[3];
      ts.transform.rotation.y = e.v[4];
      ts.transform.rotation.z = e.v[5];
      ts.transform.rotation.w = e.v[6];
      core_.setTransform(ts, authority, e.is_static);
      children_.insert(e.child);
      auto& edge = edges_[{e.parent, e.child}];
      edge.is_static = edge.is_static || e.is_static;
      if (!e.is_static)
        edge.stamps.push_back(static_cast<std::int64_t>(e.sec) * 1000000000 + e.nsec);
    }
    py::dict out;
    out["messages"] = messages;
    out["transforms"] = static_cast<long long>(entries.size());
    out["stripped"] = stripped;
    out["repeated"] = repeated;
    out["first_ns"] = first_ns;
    out["last_ns"] = last_ns;
    return out;
  }

  // [(parent, child, is_static, numpy int64 stamps (ns, sorted))] of every transform read
  // or added, frame names as given (leading slashes and all)
  py::list edges() const
  {
    py::list out;
    for (const auto& kv : edges_)
    {
      std::vector<std::int64_t> stamps(kv.second.stamps);
      std::sort(stamps.begin(), stamps.end());
      py::array_t<std::int64_t> a(static_cast<py::ssize_t>(stamps.size()));
      std::copy(stamps.begin(), stamps.end(), a.mutable_data());
      out.append(py::make_tuple(printable(names_[kv.first.first]), printable(names_[kv.first.second]),
                                kv.second.is_static, a));
    }
    return out;
  }

  void addStaticIdentity(const std::string& parent, const std::string& child,
                         const std::string& authority)
  {
    geometry_msgs::TransformStamped t;
    t.header.frame_id = parent;
    t.child_frame_id = child;
    t.transform.rotation.w = 1.0;
    core_.setTransform(t, authority, true);
    edges_[{intern(parent), intern(child)}].is_static = true;
  }

  bool hasFrame(const std::string& frame) const
  {
    return core_._frameExists(frame);
  }

  // ((x, y, z, qx, qy, qz, qw) of source in target at the stamp, "") or (None, reason):
  // tf2's canTransform wording first, as the node's TfLookup gives it.
  py::tuple lookup(const std::string& target, const std::string& source, std::int64_t stamp_ns) const
  {
    const ros::Time t = viaSeconds(stamp_ns);
    std::string error;
    if (!core_.canTransform(target, source, t, &error))
      return py::make_tuple(py::none(), printable(strip(error)));
    try
    {
      const auto tr = core_.lookupTransform(target, source, t).transform;
      return py::make_tuple(py::make_tuple(tr.translation.x, tr.translation.y, tr.translation.z,
                                           tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w),
                            std::string());
    }
    catch (const tf2::TransformException& e)
    {
      return py::make_tuple(py::none(), printable(e.what()));
    }
  }

  // (numpy (4, 4) of source in target, "") or (None, reason), without the separate
  // canTransform: the cheap lookup for the many samples of a run's length or export.
  py::tuple matrix(const std::string& target, const std::string& source, std::int64_t stamp_ns) const
  {
    geometry_msgs::Transform tr;
    try
    {
      tr = core_.lookupTransform(target, source, viaSeconds(stamp_ns)).transform;
    }
    catch (const tf2::TransformException& e)
    {
      return py::make_tuple(py::none(), printable(e.what()));
    }
    const auto& q = tr.rotation;
    const double n = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
    const double s = n > 0.0 ? 2.0 / n : 0.0;
    const double xx = q.x * q.x * s, yy = q.y * q.y * s, zz = q.z * q.z * s;
    const double xy = q.x * q.y * s, xz = q.x * q.z * s, yz = q.y * q.z * s;
    const double wx = q.w * q.x * s, wy = q.w * q.y * s, wz = q.w * q.z * s;
    py::array_t<double> out({4, 4});
    auto T = out.mutable_unchecked<2>();
    const double rows[4][4] = {{1.0 - yy - zz, xy - wz, xz + wy, tr.translation.x},
                               {xy + wz, 1.0 - xx - zz, yz - wx, tr.translation.y},
                               {xz - wy, yz + wx, 1.0 - xx - yy, tr.translation.z},
                               {0.0, 0.0, 0.0, 1.0}};
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        T(i, j) = rows[i][j];
    return py::make_tuple(std::move(out), std::string());
  }

private:
  struct Edge
  {
    bool is_static = false;
    std::vector<std::int64_t> stamps;
  };
  std::uint32_t intern(const std::string& frame)
  {
    auto it = ids_.find(frame);
    if (it != ids_.end())
      return it->second;
    names_.push_back(frame);
    return ids_[frame] = static_cast<std::uint32_t>(names_.size() - 1);
  }

  tf2::BufferCore core_;
  std::vector<std::string> names_;  // every frame name read, by id
  std::unordered_map<std::string, std::uint32_t> ids_;
  std::map<std::pair<std::uint32_t, std::uint32_t>, Edge> edges_;  // (parent id, child id)
  std::set<std::uint32_t> children_;  // every child frame a bag read so far gave a parent
};

}  // namespace

PYBIND11_MODULE(_bag_tf, m)
{
  m.doc() = "A tf2 buffer filled from ROS bags' /tf and /tf_static, for offline scoring.";
  py::register_exception<BagTfError>(m, "BagTfError", PyExc_ValueError);
  m.def("bag_info", &bagInfo, py::arg("path"),
        "dict(topics, tf_messages, static_messages, start_ns, end_ns) of a bag, from its index.");
  py::class_<BagTf>(m, "BagTf")
      .def(py::init<double>(), py::arg("cache_time_s"))
      .def("add_bag", &BagTf::addBag, py::arg("path"), py::arg("strip_frames"),
           py::arg("progress") = py::none(), py::arg("progress_offset") = 0,
           py::arg("progress_total") = 0, py::arg("keep_earlier") = false,
           "Read the bag's /tf and /tf_static into the buffer, dropping every transform "
           "whose parent or child is in strip_frames (and with keep_earlier, every one "
           "whose child frame an earlier bag gave a parent).")
      .def("add_static_identity", &BagTf::addStaticIdentity, py::arg("parent"), py::arg("child"),
           py::arg("authority"))
      .def("has_frame", &BagTf::hasFrame, py::arg("frame"))
      .def("edges", &BagTf::edges, "[(parent, child, is_static, stamps_ns)] of the transforms read")
      .def("lookup", &BagTf::lookup, py::arg("target"), py::arg("source"), py::arg("stamp_ns"))
      .def("matrix", &BagTf::matrix, py::arg("target"), py::arg("source"), py::arg("stamp_ns"));
}
