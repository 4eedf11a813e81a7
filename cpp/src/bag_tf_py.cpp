// subt_scoring._bag_tf: a TF buffer filled straight from bags, in C++, for offline scoring.
//
// `subt_score score` reads a run's /tf and /tf_static into a TF buffer with tf2's
// semantics (tf_buffer.h: tf2::BufferCore's rules and arithmetic, without ROS) and
// looks transforms up at the report stamps. Doing the bag read (bag_reader.h, which
// checks every offset, so a damaged bag is an error, not a crash), the decoding
// (tf_message.h) and the tf2 insertion here, rather than record by record in Python, is
// what makes offline scoring of a long run take seconds. Two layers:
// - TfLoad, the container layer's output: one bag's transforms decoded, with their
//   record times, the strip rule applied; a ROS 1 bag is read into it here, rosbag2's
//   CDR messages are handed to it by the Python reader (subt_scoring.bags);
// - BagTf.add, the one insertion path: every load goes into the buffer the same way, in
//   record-time order, as rosbag plays them (a stable sort: ties keep the file's order).
//
//   bag_info(path) -> dict: topics, tf_messages, static_messages, start_ns, end_ns (ROS 1)
//   TfLoad(strip_frames)
//     .read_ros1(path, progress=None, progress_offset=0, progress_total=0)
//     .add_cdr([(topic or rosbags connection, record_ns, bytes)])
//     .messages, .stats() -> dict: messages, transforms, stripped, first_ns, last_ns
//         (record times; -1 if none), bytes_read, reads (of a ROS 1 bag's file)
//   BagTf(cache_time_s)
//     .add(load, authority, keep_earlier=False) -> load.stats(), `repeated`,
//         `repeated_stamps` and `invalid`, the load emptied; keep_earlier: a transform whose child frame
//         an earlier bag gave a parent is left out (counted in `repeated`): a recording
//         repeats the run's own TF; a sample whose stamp its child already has is counted
//         in `repeated_stamps`, per link in repeated_stamps(), not inserted (tf_rules.h);
//         so is one tf2 refuses for its values (a NaN, a denormalized quaternion), in
//         `invalid`, per link in invalid_transforms()
//     .add_static_identity(parent, child, authority)
//     .has_frame(frame) -> bool
//     .edges() -> [(parent, child, is_static, numpy int64 stamps_ns)], for TF-gap checks
//     .schedule() -> [(parent, child, numpy int64 stamps_ns, numpy int64 record_ns)] of the
//         dynamic transforms, in record-time order: when playback publishes each sample
//     .repeated_stamps() -> [("parent -> child", n)]: samples not inserted, their stamp repeated
//     .invalid_transforms() -> [("parent -> child", n)]: samples not inserted, tf2 refuses them
//     .lookup(target, source, stamp_ns, at_edge=False) -> ((x, y, z, qx, qy, qz, qw), "") or
//         (None, reason); at_edge: the edge rule (tf_rules.h) when the buffer alone cannot
//     .matrix(target, source, stamp_ns) -> (numpy (4, 4), "") or (None, reason)
//   BagTfError (subclass of ValueError): a record that is not a TFMessage, a bag that
//     cannot be read; its message is "what was expected\nwhat was found", naming the
//     topic and the record time.
//
// The scoring node uses tf2 through tf2_py, which converts every stamp (of a transform
// set and of a lookup) to double seconds (rospy's to_sec) and back with
// ros::Time::fromSec. The same round trip is made here (tf2StampNs), so the buffer
// holds the node's very stamps and a lookup returns the node's very numbers.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <subt_scoring/bag_reader.h>
#include <subt_scoring/tf_buffer.h>
#include <subt_scoring/tf_message.h>
#include <subt_scoring/tf_rules.h>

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

// A lookup's stamp as tf2_py passes it: rospy.Time.to_sec(), then ros::Time::fromSec.
std::uint64_t viaSeconds(std::int64_t stamp_ns)
{
  if (stamp_ns < 0)
    throw py::value_error("a negative stamp");
  return subt_scoring::tf2StampNs(static_cast<std::uint32_t>(stamp_ns / 1000000000),
                                  static_cast<std::uint32_t>(stamp_ns % 1000000000));
}

std::string lstripSlash(const std::string& frame)
{
  std::size_t i = 0;
  while (i < frame.size() && frame[i] == '/')
    ++i;
  return frame.substr(i);
}

// A record time as sec.nsec (as ros::Time's fromNSec makes it: uint32 seconds)
std::string stampText(std::int64_t record_ns)
{
  const std::uint64_t t = static_cast<std::uint64_t>(record_ns < 0 ? 0 : record_ns);
  std::ostringstream out;
  out << static_cast<std::uint32_t>(t / 1000000000) << '.';
  out.width(9);
  out.fill('0');
  out << t % 1000000000;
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

// The container layer's output for one bag: its /tf and /tf_static decoded, frame names
// interned, the strip rule applied (decided once per frame), in the order read, with
// each message's record time. Every container fills one (a ROS 1 bag read here in C++,
// rosbag2's CDR messages handed over by the Python reader); BagTf::add then puts it
// into tf2 the one way, so every container gets the same rules.
class TfLoad
{
public:
  struct Entry
  {
    std::int64_t record_ns;
    std::uint32_t sec, nsec;
    std::uint32_t parent, child;  // ids in names
    bool is_static;
    double v[7];
  };

  explicit TfLoad(const std::vector<std::string>& strip_frames)
  {
    for (const auto& f : strip_frames)
      drop_.insert(lstripSlash(f));
  }

  // A ROS 1 bag's /tf and /tf_static, read by bag_reader.h.
  void readRos1(const std::string& path, py::object progress, long long progress_offset,
                long long progress_total)
  {
    const std::string md5 = subt_scoring::kTfMessageMd5;
    try
    {
      subt_scoring::BagFile bag(path);
      bag.forEachMessage({kTf, kTfStatic}, [&](const subt_scoring::BagConnection& c, std::int64_t t,
                                               const std::uint8_t* data, std::size_t size) {
        if (c.md5sum != md5)
          throw BagTfError("tf2_msgs/TFMessage messages on " + c.topic + "\ngot " +
                           (c.type.empty() ? std::string("another type") : c.type));
        try
        {
          subt_scoring::decodeTfMessage(data, size, decoded_);
        }
        catch (const std::runtime_error& e)
        {
          throw BagTfError("a serialized tf2_msgs/TFMessage\nthe " + c.topic + " message at t=" +
                           stampText(t) + " is not one (" + e.what() + ")");
        }
        add(t, c.topic == kTfStatic);
        if (!progress.is_none() && messages_ % 4096 == 0)
          progress(progress_offset + messages_, progress_total, path);
      });
      const auto read = bag.readStats();
      bytes_read_ += read.bytes;
      reads_ += read.reads;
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
  }

  // CDR-serialized tf2_msgs/msg/TFMessage messages: a list of (connection, record time
  // ns, bytes) as rosbags yields them, the connection a topic name or an object with
  // one (its `topic`, looked up once per connection object); /tf_static is static.
  void addCdr(const py::list& messages)
  {
    std::vector<std::pair<PyObject*, std::string>> topics;  // connection -> topic, this call
    for (const py::handle item : messages)
    {
      const auto t = py::reinterpret_borrow<py::tuple>(item);
      PyObject* connection = t[0].ptr();
      const std::string* topic = nullptr;
      for (const auto& kv : topics)
        if (kv.first == connection)
          topic = &kv.second;
      if (!topic)
      {
        const py::handle c = t[0];
        topics.emplace_back(connection, py::isinstance<py::str>(c) ? c.cast<std::string>()
                                                                    : c.attr("topic").cast<std::string>());
        topic = &topics.back().second;
      }
      const std::int64_t record_ns = t[1].cast<std::int64_t>();
      char* data = nullptr;
      Py_ssize_t size = 0;
      if (PyBytes_AsStringAndSize(t[2].ptr(), &data, &size) != 0)
        throw py::error_already_set();
      try
      {
        subt_scoring::decodeTfMessageCdr(reinterpret_cast<const std::uint8_t*>(data),
                                         static_cast<std::size_t>(size), decoded_);
      }
      catch (const std::runtime_error& e)
      {
        throw BagTfError("a CDR-serialized tf2_msgs/msg/TFMessage\nthe " + *topic + " message at t=" +
                         stampText(record_ns) +
                         " is not one (" + e.what() + ")");
      }
      add(record_ns, *topic == kTfStatic);
    }
  }

  long long messages() const { return messages_; }

  py::dict stats() const
  {
    py::dict out;
    out["messages"] = messages_;
    out["transforms"] = static_cast<long long>(entries_.size());
    out["stripped"] = stripped_;
    out["first_ns"] = first_ns_;
    out["last_ns"] = last_ns_;
    out["bytes_read"] = bytes_read_;
    out["reads"] = reads_;
    return out;
  }

  std::vector<Entry>& entries() { return entries_; }
  const std::vector<std::string>& names() const { return names_; }

private:
  // the transforms of the message just decoded, recorded at t
  void add(std::int64_t t, bool is_static)
  {
    first_ns_ = first_ns_ < 0 ? t : std::min(first_ns_, t);
    last_ns_ = std::max(last_ns_, t);
    ++messages_;
    for (const auto& d : decoded_)
    {
      const std::uint32_t parent = intern(d.parent), child = intern(d.child);
      if (dropped_[parent] || dropped_[child])
      {
        ++stripped_;
        continue;
      }
      Entry e{t, d.sec, d.nsec, parent, child, is_static, {}};
      std::copy(d.translation, d.translation + 3, e.v);
      std::copy(d.rotation, d.rotation + 4, e.v + 3);
      entries_.push_back(e);
    }
  }

  std::uint32_t intern(const std::string& frame)
  {
    auto it = ids_.find(frame);
    if (it != ids_.end())
      return it->second;
    names_.push_back(frame);
    dropped_.push_back(drop_.count(lstripSlash(frame)) != 0);
    return ids_[frame] = static_cast<std::uint32_t>(names_.size() - 1);
  }

  std::set<std::string> drop_;
  std::vector<std::string> names_;
  std::vector<bool> dropped_;  // per frame id: stripped
  std::unordered_map<std::string, std::uint32_t> ids_;
  std::vector<subt_scoring::SerializedTransform> decoded_;
  std::vector<Entry> entries_;
  long long messages_ = 0, stripped_ = 0;
  std::int64_t first_ns_ = -1, last_ns_ = -1;
  unsigned long long bytes_read_ = 0, reads_ = 0;
};

class BagTf
{
public:
  explicit BagTf(double cache_time_s) : core_(cache_time_s)
  {
  }

  // Puts a bag's decoded TF into the buffer, in record-time order as rosbag plays it (a
  // stable sort: ties keep the order of the file), every stamp through double seconds
  // as tf2_py passes it; with keep_earlier, not the transforms of a child frame an
  // earlier bag gave a parent; never a sample whose stamp its child already has
  // (counted per link, tf_rules.h: tf2 would print two lines for it), nor one tf2
  // refuses for its values (counted per link, tf_rules.h: tf2 would print a line for
  // it). The load is emptied. Returns its stats(), `repeated`, `repeated_stamps` and
  // `invalid`.
  // (`authority`: tf2 keeps it per frame for its frame listings only; this buffer has none)
  py::dict add(TfLoad& load, const std::string& /*authority*/, bool keep_earlier)
  {
    const std::set<std::uint32_t> earlier_children = children_;
    std::vector<TfLoad::Entry>& entries = load.entries();
    std::vector<std::uint32_t> ids;  // the load's frame ids -> ours
    ids.reserve(load.names().size());
    for (const auto& name : load.names())
      ids.push_back(intern(name));
    py::dict out = load.stats();
    std::stable_sort(entries.begin(), entries.end(),
                     [](const TfLoad::Entry& a, const TfLoad::Entry& b) { return a.record_ns < b.record_ns; });
    subt_scoring::TfTransform tr;
    long long repeated = 0, repeated_stamps = 0, invalid = 0;
    for (const TfLoad::Entry& e : entries)
    {
      const std::uint32_t parent = ids[e.parent], child = ids[e.child];
      if (keep_earlier && earlier_children.count(child))
      {
        ++repeated;
        continue;
      }
      const std::uint64_t stamp = subt_scoring::tf2StampNs(e.sec, e.nsec);
      std::copy(e.v, e.v + 3, tr.translation);
      std::copy(e.v + 3, e.v + 7, tr.rotation);
      // first: tf2 refuses such a sample before it looks at its stamp
      if (invalid_.check(names_[parent], names_[child], tr) != subt_scoring::TfInvalid::kValid)
      {
        ++invalid;
        continue;
      }
      if (!e.is_static && repeats_.check(names_[parent], names_[child], stamp) != subt_scoring::TfRepeats::kNew)
      {
        ++repeated_stamps;
        continue;
      }
      core_.setTransform(names_[parent], names_[child], stamp, tr, e.is_static);
      children_.insert(child);
      auto& edge = edges_[{parent, child}];
      edge.is_static = edge.is_static || e.is_static;
      if (!e.is_static)
      {
        edge.stamps.push_back(static_cast<std::int64_t>(e.sec) * 1000000000 + e.nsec);
        edge.records.push_back(e.record_ns);
      }
    }
    out["transforms"] = static_cast<long long>(entries.size()) - repeated - repeated_stamps - invalid;
    out["repeated"] = repeated;
    out["repeated_stamps"] = repeated_stamps;
    out["invalid"] = invalid;
    std::vector<TfLoad::Entry>().swap(entries);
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

  // [(parent, child, numpy int64 stamps_ns, numpy int64 record_ns)] of every dynamic
  // transform read, its samples in the order rosbag plays them (record time) with the
  // record time of each: when the player publishes what (lockstep.py)
  py::list schedule() const
  {
    py::list out;
    for (const auto& kv : edges_)
    {
      if (kv.second.is_static || kv.second.stamps.empty())
        continue;
      const std::vector<std::int64_t>& stamps = kv.second.stamps;
      py::array_t<std::int64_t> s(static_cast<py::ssize_t>(stamps.size()));
      py::array_t<std::int64_t> r(static_cast<py::ssize_t>(stamps.size()));
      std::copy(stamps.begin(), stamps.end(), s.mutable_data());
      std::copy(kv.second.records.begin(), kv.second.records.end(), r.mutable_data());
      out.append(py::make_tuple(printable(names_[kv.first.first]), printable(names_[kv.first.second]),
                                s, r));
    }
    return out;
  }

  void addStaticIdentity(const std::string& parent, const std::string& child, const std::string& /*authority*/)
  {
    core_.setTransform(parent, child, 0, subt_scoring::TfTransform(), true);
    edges_[{intern(parent), intern(child)}].is_static = true;
  }

  bool hasFrame(const std::string& frame) const
  {
    return core_.frameExists(frame);
  }

  // [("parent -> child", samples not inserted because their stamp repeated)]
  py::list repeated_stamps() const
  {
    return linkCounts(repeats_.counts());
  }

  // [("parent -> child", samples not inserted because tf2 refuses their values)]
  py::list invalid_transforms() const
  {
    return linkCounts(invalid_.counts());
  }

  // ((x, y, z, qx, qy, qz, qw) of source in target at the stamp, "") or (None, reason):
  // tf2's canTransform wording first, as the node's TfLookup gives it. `at_edge`: a
  // stamp at most 1 us outside the chain's samples is looked up at their end.
  py::tuple lookup(const std::string& target, const std::string& source, std::int64_t stamp_ns,
                   bool at_edge) const
  {
    std::uint64_t t = viaSeconds(stamp_ns);
    std::string error;
    const auto can = [&](std::uint64_t ns) { return core_.canTransform(target, source, ns); };
    if (!core_.canTransform(target, source, t, &error) &&
        !(at_edge && subt_scoring::edgeStamp(can, t, subt_scoring::kEdgeToleranceNs, &t)))
      return py::make_tuple(py::none(), printable(strip(error)));
    try
    {
      const subt_scoring::TfTransform tr = core_.lookupTransform(target, source, t);
      const double* v = tr.translation;
      const double* q = tr.rotation;
      return py::make_tuple(py::make_tuple(v[0], v[1], v[2], q[0], q[1], q[2], q[3]), std::string());
    }
    catch (const subt_scoring::TfError& e)
    {
      return py::make_tuple(py::none(), printable(e.what()));
    }
  }

  // (numpy (4, 4) of source in target, "") or (None, reason), without the separate
  // canTransform: the cheap lookup for the many samples of a run's length or export.
  py::tuple matrix(const std::string& target, const std::string& source, std::int64_t stamp_ns) const
  {
    subt_scoring::TfTransform tr;
    try
    {
      tr = core_.lookupTransform(target, source, viaSeconds(stamp_ns));
    }
    catch (const subt_scoring::TfError& e)
    {
      return py::make_tuple(py::none(), printable(e.what()));
    }
    const double* v = tr.translation;
    const double x = tr.rotation[0], y = tr.rotation[1], z = tr.rotation[2], w = tr.rotation[3];
    const double n = x * x + y * y + z * z + w * w;
    const double s = n > 0.0 ? 2.0 / n : 0.0;
    const double xx = x * x * s, yy = y * y * s, zz = z * z * s;
    const double xy = x * y * s, xz = x * z * s, yz = y * z * s;
    const double wx = w * x * s, wy = w * y * s, wz = w * z * s;
    py::array_t<double> out({4, 4});
    auto T = out.mutable_unchecked<2>();
    const double rows[4][4] = {{1.0 - yy - zz, xy - wz, xz + wy, v[0]},
                               {xy + wz, 1.0 - xx - zz, yz - wx, v[1]},
                               {xz - wy, yz + wx, 1.0 - xx - yy, v[2]},
                               {0.0, 0.0, 0.0, 1.0}};
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        T(i, j) = rows[i][j];
    return py::make_tuple(std::move(out), std::string());
  }

private:
  static py::list linkCounts(const std::vector<std::pair<std::string, long long>>& counts)
  {
    py::list out;
    for (const auto& kv : counts)
      out.append(py::make_tuple(printable(kv.first), kv.second));
    return out;
  }

  struct Edge
  {
    bool is_static = false;
    std::vector<std::int64_t> stamps;   // as inserted: in record-time order
    std::vector<std::int64_t> records;  // each one's record time (a static identity: none)
  };
  std::uint32_t intern(const std::string& frame)
  {
    auto it = ids_.find(frame);
    if (it != ids_.end())
      return it->second;
    names_.push_back(frame);
    return ids_[frame] = static_cast<std::uint32_t>(names_.size() - 1);
  }

  subt_scoring::TfBuffer core_;
  subt_scoring::TfRepeats repeats_;
  subt_scoring::TfInvalid invalid_;
  std::vector<std::string> names_;  // every frame name read, by id
  std::unordered_map<std::string, std::uint32_t> ids_;
  std::map<std::pair<std::uint32_t, std::uint32_t>, Edge> edges_;  // (parent id, child id)
  std::set<std::uint32_t> children_;  // every child frame a bag read so far gave a parent
};

}  // namespace

PYBIND11_MODULE(_bag_tf, m)
{
  m.doc() = "A TF buffer with tf2's semantics filled from bags' /tf and /tf_static, for offline scoring.";
  m.attr("__version__") = SUBT_SCORING_VERSION;
  py::register_exception<BagTfError>(m, "BagTfError", PyExc_ValueError);
  m.def("bag_info", &bagInfo, py::arg("path"),
        "dict(topics, tf_messages, static_messages, start_ns, end_ns) of a bag, from its index.");
  py::class_<TfLoad>(m, "TfLoad")
      .def(py::init<const std::vector<std::string>&>(), py::arg("strip_frames"))
      .def("read_ros1", &TfLoad::readRos1, py::arg("path"), py::arg("progress") = py::none(),
           py::arg("progress_offset") = 0, py::arg("progress_total") = 0,
           "Decode a ROS 1 bag's /tf and /tf_static.")
      .def("add_cdr", &TfLoad::addCdr, py::arg("messages"),
           "Decode [(topic or connection, record_ns, CDR bytes)] of tf2_msgs/msg/TFMessage.")
      .def_property_readonly("messages", &TfLoad::messages)
      .def("stats", &TfLoad::stats);
  py::class_<subt_scoring::Lz4FrameWriter>(m, "Lz4FrameWriter",
                                           "One LZ4 frame as roslz4 writes a bag's lz4 chunk (1 MiB "
                                           "independent blocks, a content checksum).")
      .def(py::init<>())
      .def(
          "compress",
          [](subt_scoring::Lz4FrameWriter& w, py::bytes data) {
            char* p = nullptr;
            Py_ssize_t n = 0;
            PyBytes_AsStringAndSize(data.ptr(), &p, &n);
            std::string out;
            {
              py::gil_scoped_release unlocked;
              out = w.compress(reinterpret_cast<const std::uint8_t*>(p), static_cast<std::size_t>(n));
            }
            return py::bytes(out);
          },
          py::arg("data"), "The frame's next bytes for `data` (whole blocks only; may be empty).")
      .def(
          "flush", [](subt_scoring::Lz4FrameWriter& w) { return py::bytes(w.finish()); },
          "The rest of the frame: the last block, the end mark and the checksum.");
  py::class_<BagTf>(m, "BagTf")
      .def(py::init<double>(), py::arg("cache_time_s"))
      .def("add", &BagTf::add, py::arg("load"), py::arg("authority"), py::arg("keep_earlier") = false,
           "Put a TfLoad's transforms into the buffer (record-time order), with keep_earlier "
           "leaving out every one whose child frame an earlier bag gave a parent; returns "
           "its stats.")
      .def("add_static_identity", &BagTf::addStaticIdentity, py::arg("parent"), py::arg("child"),
           py::arg("authority"))
      .def("has_frame", &BagTf::hasFrame, py::arg("frame"))
      .def("edges", &BagTf::edges, "[(parent, child, is_static, stamps_ns)] of the transforms read")
      .def("schedule", &BagTf::schedule,
           "[(parent, child, stamps_ns, record_ns)] of the dynamic transforms, in record-time order")
      .def("repeated_stamps", &BagTf::repeated_stamps,
           "[(\"parent -> child\", n)] of samples whose stamp repeated")
      .def("invalid_transforms", &BagTf::invalid_transforms,
           "[(\"parent -> child\", n)] of samples tf2 refuses for their values (NaN, quaternion)")
      .def("lookup", &BagTf::lookup, py::arg("target"), py::arg("source"), py::arg("stamp_ns"),
           py::arg("at_edge") = false)
      .def("matrix", &BagTf::matrix, py::arg("target"), py::arg("source"), py::arg("stamp_ns"));
}
