// A small, bounds-checked reader of ROS bag files (format 2.0), for the TF of a run.
//
// Offline scoring reads nothing of a bag but /tf and /tf_static. rosbag's own C++
// reader trusts the offsets in a bag's index and in its chunks, so a bag damaged on
// disk can crash it; this reader checks every length and offset against the bytes
// it holds and reports damage as a BagFormatError instead. It reads the index (the
// connection and chunk-info records at the end of the file), then each chunk that
// holds a wanted connection, decompressed (none, bz2 or lz4), record by record.
//
// Format (http://wiki.ros.org/Bags/Format/2.0): "#ROSBAG V2.0\n", then records, each
// a header (uint32 length, fields "name=value" each prefixed by a uint32 length) and
// data (uint32 length, bytes); all integers little endian.
#ifndef SUBT_SCORING_BAG_READER_H
#define SUBT_SCORING_BAG_READER_H

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace subt_scoring
{

// what() is "what was expected\nwhat was found"
struct BagFormatError : std::runtime_error
{
  BagFormatError(const std::string& expected, const std::string& found)
    : std::runtime_error(expected + "\n" + found)
  {
  }
};

struct BagConnection
{
  std::uint32_t id = 0;
  std::string topic, type, md5sum;
};

struct BagChunkInfo
{
  std::uint64_t position = 0;
  std::int64_t start_ns = 0, end_ns = 0;
  std::map<std::uint32_t, std::uint32_t> counts;  // connection id -> messages in the chunk
};

class BagFile
{
public:
  // Opens the bag and reads its index; throws BagFormatError (not a bag, not indexed,
  // damaged) or std::runtime_error (cannot be read).
  explicit BagFile(const std::string& path);
  ~BagFile();
  BagFile(const BagFile&) = delete;
  BagFile& operator=(const BagFile&) = delete;

  const std::vector<BagConnection>& connections() const { return connections_; }
  const std::vector<BagChunkInfo>& chunks() const { return chunks_; }
  // messages on connections with this topic, from the index
  std::uint64_t messageCount(const std::string& topic) const;
  // first and last record time of any message (0, 0 when there are none)
  std::int64_t startNs() const;
  std::int64_t endNs() const;

  using Visitor = std::function<void(const BagConnection& connection, std::int64_t record_time_ns,
                                     const std::uint8_t* data, std::size_t size)>;
  // Every message of the connections whose topic is in `topics`, chunk by chunk in file
  // order, each chunk's in the order written.
  void forEachMessage(const std::set<std::string>& topics, const Visitor& visit) const;

private:
  std::vector<std::uint8_t> readAt(std::uint64_t position, std::uint64_t size, const char* what) const;
  void readIndex();

  std::string path_;
  int fd_ = -1;
  std::uint64_t file_size_ = 0;
  std::vector<BagConnection> connections_;
  std::map<std::uint32_t, std::size_t> connection_index_;
  std::vector<BagChunkInfo> chunks_;
};

// One transform of a tf2_msgs/TFMessage, as serialized.
struct SerializedTransform
{
  std::uint32_t sec = 0, nsec = 0;
  std::string parent, child;
  double translation[3] = {0.0, 0.0, 0.0};
  double rotation[4] = {0.0, 0.0, 0.0, 1.0};  // x y z w
};

// Decodes a serialized tf2_msgs/TFMessage; throws std::runtime_error when the bytes
// are not one (too short, lengths that do not fit, bytes left over).
void decodeTfMessage(const std::uint8_t* data, std::size_t size, std::vector<SerializedTransform>& out);

}  // namespace subt_scoring

#endif  // SUBT_SCORING_BAG_READER_H
