// A small, bounds-checked reader of ROS bag files (format 2.0), for the TF of a run.
//
// Offline scoring reads nothing of a bag but /tf and /tf_static. rosbag's own C++
// reader trusts the offsets in a bag's index and in its chunks, so a bag damaged on
// disk can crash it; this reader checks every length and offset against the bytes
// it holds and reports damage as a BagFormatError instead. It reads the index (the
// connection and chunk-info records at the end of the file), then each chunk that
// holds a wanted connection:
// - an uncompressed chunk through the IndexData records that follow it (each
//   connection's message times and offsets in the chunk): only the wanted message
//   records are read, one small read each (neighbours merged), so the LiDAR and
//   camera bytes of a real robot's bag are never read;
// - a bz2 or lz4 chunk decompressed as far as its last wanted message (the index
//   says where), a piece at a time: a real robot's chunks usually end with the big
//   message that closed them, which then is neither read nor decompressed whole.
// Chunks are loaded by two threads ahead of the caller where there are several (on a
// machine with more than one core), a few chunks at most in flight; the caller sees
// the messages in file order all the same.
//
// Format (http://wiki.ros.org/Bags/Format/2.0): "#ROSBAG V2.0\n", then records, each
// a header (uint32 length, fields "name=value" each prefixed by a uint32 length) and
// data (uint32 length, bytes); all integers little endian.
#ifndef SUBT_SCORING_BAG_READER_H
#define SUBT_SCORING_BAG_READER_H

#include <atomic>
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
  // order, each chunk's in the order written. The visitor runs on the calling thread.
  void forEachMessage(const std::set<std::string>& topics, const Visitor& visit) const;

  // What forEachMessage read of the file, for the benchmark: bytes and read calls.
  struct ReadStats
  {
    std::uint64_t bytes = 0, reads = 0;
  };
  ReadStats readStats() const;

  struct LoadedChunk;  // the wanted messages of one chunk, copied out of it
  struct IndexEntry    // from a chunk's IndexData: a message of `conn` at `offset` in its data
  {
    std::uint32_t offset;
    std::uint32_t conn;
    std::int64_t time_ns;
  };

private:
  std::vector<IndexEntry> readChunkIndex(const BagChunkInfo& chunk, std::uint64_t index_at,
                                         std::uint32_t chunk_size) const;
  std::vector<std::uint8_t> readAt(std::uint64_t position, std::uint64_t size, const char* what) const;
  void readAt(std::uint64_t position, std::uint64_t size, const char* what, std::vector<std::uint8_t>& out) const;
  void readIndex();
  // The wanted messages of one chunk (thread-safe: pread and const members only)
  LoadedChunk loadChunk(const BagChunkInfo& chunk, const std::set<std::uint32_t>& wanted) const;
  std::vector<std::uint8_t> decompressPrefix(const std::string& compression, std::uint64_t chunk_at,
                                             std::uint64_t data_at, std::uint32_t stored_size,
                                             std::uint32_t size, std::uint32_t need) const;

  std::string path_;
  int fd_ = -1;
  std::uint64_t file_size_ = 0;
  std::vector<BagConnection> connections_;
  std::map<std::uint32_t, std::size_t> connection_index_;
  std::vector<BagChunkInfo> chunks_;
  mutable std::atomic<std::uint64_t> bytes_read_{0}, reads_{0};
};

// The writing side of a bag's lz4 chunks: one LZ4 frame, fed piece by piece. The frame
// is roslz4's (rosbag's writer): blocks of at most 1 MiB (block size id 6), independent,
// no block checksums, a content checksum, no content size; each block is filled whole
// before it is compressed, so the bytes do not depend on how the input is cut.
// liblz4's frame API with those preferences writes those bytes (test_ros1_writer checks
// them against rosbag's lz4 bags).
class Lz4FrameWriter
{
public:
  Lz4FrameWriter();
  ~Lz4FrameWriter();
  Lz4FrameWriter(const Lz4FrameWriter&) = delete;
  Lz4FrameWriter& operator=(const Lz4FrameWriter&) = delete;
  // the frame's next bytes for `data` (the header with the first call); may be empty
  std::string compress(const std::uint8_t* data, std::size_t size);
  // the rest of the frame: the last block, the end mark and the checksum
  std::string finish();

private:
  void* context_;
  bool started_ = false;
  bool finished_ = false;
  std::string begin();
};

}  // namespace subt_scoring

#endif  // SUBT_SCORING_BAG_READER_H
