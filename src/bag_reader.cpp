// The bounds-checked ROS bag 2.0 reader of include/subt_scoring/bag_reader.h.
#include <subt_scoring/bag_reader.h>

#include <bzlib.h>
#include <roslz4/lz4s.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>
#include <sstream>

namespace subt_scoring
{
namespace
{

const char kMagic[] = "#ROSBAG V2.0\n";
const std::size_t kMagicSize = sizeof(kMagic) - 1;

enum Op : std::uint8_t
{
  kMessageData = 0x02,
  kBagHeader = 0x03,
  kIndexData = 0x04,
  kChunk = 0x05,
  kChunkInfo = 0x06,
  kConnection = 0x07
};

std::string at(std::uint64_t offset)
{
  std::ostringstream out;
  out << " at byte " << offset;
  return out.str();
}

[[noreturn]] void damaged(const std::string& what)
{
  throw BagFormatError("a readable ROS bag", "it is damaged: " + what);
}

std::uint32_t u32(const std::uint8_t* p)
{
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 |
         std::uint32_t(p[3]) << 24;
}

std::uint64_t u64(const std::uint8_t* p)
{
  return std::uint64_t(u32(p)) | std::uint64_t(u32(p + 4)) << 32;
}

std::int64_t timeNs(const std::uint8_t* p)
{
  return std::int64_t(u32(p)) * 1000000000 + u32(p + 4);
}

// A record's header fields (name -> value bytes) and its data, inside a byte range.
struct Record
{
  std::map<std::string, std::string> fields;
  const std::uint8_t* data = nullptr;
  std::uint32_t data_size = 0;
  std::size_t end = 0;  // offset just past the record

  bool has(const char* name) const { return fields.count(name) != 0; }

  const std::string& field(const char* name, std::size_t size, std::uint64_t where) const
  {
    auto it = fields.find(name);
    if (it == fields.end())
      damaged(std::string("a record without its ") + name + " field" + at(where));
    if (size && it->second.size() != size)
      damaged(std::string("a ") + name + " field of " + std::to_string(it->second.size()) +
              " bytes" + at(where));
    return it->second;
  }
  std::uint8_t op(std::uint64_t where) const { return std::uint8_t(field("op", 1, where)[0]); }
  std::uint32_t u32Field(const char* name, std::uint64_t where) const
  {
    return u32(reinterpret_cast<const std::uint8_t*>(field(name, 4, where).data()));
  }
  std::uint64_t u64Field(const char* name, std::uint64_t where) const
  {
    return u64(reinterpret_cast<const std::uint8_t*>(field(name, 8, where).data()));
  }
  std::int64_t timeField(const char* name, std::uint64_t where) const
  {
    return timeNs(reinterpret_cast<const std::uint8_t*>(field(name, 8, where).data()));
  }
};

// Fields "name=value", each prefixed by its uint32 length, filling [p, p + size).
std::map<std::string, std::string> parseFields(const std::uint8_t* p, std::size_t size,
                                               std::uint64_t where)
{
  std::map<std::string, std::string> out;
  std::size_t i = 0;
  while (i < size)
  {
    if (size - i < 4)
      damaged("a header field cut short" + at(where + i));
    const std::uint32_t n = u32(p + i);
    i += 4;
    if (n > size - i)
      damaged("a header field longer than its header" + at(where + i));
    const char* f = reinterpret_cast<const char*>(p + i);
    const char* eq = static_cast<const char*>(std::memchr(f, '=', n));
    if (!eq)
      damaged("a header field without '='" + at(where + i));
    out[std::string(f, eq)] = std::string(eq + 1, f + n);
    i += n;
  }
  return out;
}

// The record starting at `offset` of [base, base + size); `where` is base's file offset.
Record parseRecord(const std::uint8_t* base, std::size_t size, std::size_t offset, std::uint64_t where)
{
  Record r;
  if (size - offset < 4)
    damaged("a record cut short" + at(where + offset));
  const std::uint32_t header_size = u32(base + offset);
  std::size_t i = offset + 4;
  if (header_size > size - i)
    damaged("a record header longer than what holds it" + at(where + offset));
  r.fields = parseFields(base + i, header_size, where + i);
  i += header_size;
  if (size - i < 4)
    damaged("a record without its data length" + at(where + i));
  r.data_size = u32(base + i);
  i += 4;
  if (r.data_size > size - i)
    damaged("record data longer than what holds it" + at(where + offset));
  r.data = base + i;
  r.end = i + r.data_size;
  return r;
}

}  // namespace

BagFile::BagFile(const std::string& path) : path_(path)
{
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0)
    throw std::runtime_error(std::strerror(errno));
  struct stat st;
  if (::fstat(fd_, &st) != 0)
  {
    const int e = errno;
    ::close(fd_);
    throw std::runtime_error(std::strerror(e));
  }
  file_size_ = static_cast<std::uint64_t>(st.st_size);
  try
  {
    readIndex();
  }
  catch (...)
  {
    ::close(fd_);
    throw;
  }
}

BagFile::~BagFile()
{
  if (fd_ >= 0)
    ::close(fd_);
}

std::vector<std::uint8_t> BagFile::readAt(std::uint64_t position, std::uint64_t size, const char* what) const
{
  if (position > file_size_ || size > file_size_ - position)
    damaged(std::string(what) + " past the end of the file" + at(position));
  std::vector<std::uint8_t> out(static_cast<std::size_t>(size));
  std::size_t got = 0;
  while (got < out.size())
  {
    const ssize_t n = ::pread(fd_, out.data() + got, out.size() - got, static_cast<off_t>(position + got));
    if (n < 0 && errno == EINTR)
      continue;
    if (n <= 0)
      throw std::runtime_error(n < 0 ? std::strerror(errno) : "the file ended while reading it");
    got += static_cast<std::size_t>(n);
  }
  return out;
}

void BagFile::readIndex()
{
  if (file_size_ < kMagicSize + 8)
    throw BagFormatError("a ROS bag", file_size_ ? "it is too short to be one" : "it is empty");
  {
    const auto magic = readAt(0, kMagicSize, "the format line");
    if (std::memcmp(magic.data(), kMagic, kMagicSize) != 0)
    {
      if (std::memcmp(magic.data(), "#ROSBAG V", 9) == 0)
        throw BagFormatError("a ROS bag of format 2.0", "it is of another version");
      throw BagFormatError("a ROS bag", "it does not start with #ROSBAG V2.0");
    }
  }
  // the bag header record, padded to 4 kB by rosbag; read what the file holds of it
  const std::uint64_t head_size = std::min<std::uint64_t>(file_size_ - kMagicSize, 1 << 16);
  const auto head = readAt(kMagicSize, head_size, "the bag header");
  const Record header = parseRecord(head.data(), head.size(), 0, kMagicSize);
  if (header.op(kMagicSize) != kBagHeader)
    damaged("no bag header record after the format line");
  const std::uint64_t index_pos = header.u64Field("index_pos", kMagicSize);
  const std::uint32_t conn_count = header.u32Field("conn_count", kMagicSize);
  const std::uint32_t chunk_count = header.u32Field("chunk_count", kMagicSize);
  if (index_pos == 0)
    throw BagFormatError("an indexed ROS bag", "it is not indexed (rosbag reindex it first)");
  if (index_pos < kMagicSize || index_pos > file_size_)
    damaged("an index position past the end of the file");

  const auto index = readAt(index_pos, file_size_ - index_pos, "the index");
  std::size_t offset = 0;
  while (offset < index.size())
  {
    const std::uint64_t where = index_pos + offset;
    const Record r = parseRecord(index.data(), index.size(), offset, index_pos);
    const std::uint8_t op = r.op(where);
    if (op == kConnection)
    {
      BagConnection c;
      c.id = r.u32Field("conn", where);
      c.topic = r.field("topic", 0, where);
      const auto info = parseFields(r.data, r.data_size, where);
      auto get = [&info](const char* name) {
        auto it = info.find(name);
        return it == info.end() ? std::string() : it->second;
      };
      c.type = get("type");
      c.md5sum = get("md5sum");
      if (!connection_index_.count(c.id))
      {
        connection_index_[c.id] = connections_.size();
        connections_.push_back(c);
      }
    }
    else if (op == kChunkInfo)
    {
      BagChunkInfo ci;
      ci.position = r.u64Field("chunk_pos", where);
      ci.start_ns = r.timeField("start_time", where);
      ci.end_ns = r.timeField("end_time", where);
      const std::uint32_t n = r.u32Field("count", where);
      if (std::uint64_t(n) * 8 != r.data_size)
        damaged("a chunk info of " + std::to_string(n) + " connections in " +
                std::to_string(r.data_size) + " bytes" + at(where));
      for (std::uint32_t k = 0; k < n; ++k)
        ci.counts[u32(r.data + 8 * k)] += u32(r.data + 8 * k + 4);
      chunks_.push_back(ci);
    }
    else
    {
      damaged("a record of op " + std::to_string(op) + " in the index" + at(where));
    }
    offset = r.end;
  }
  if (connections_.size() != conn_count || chunks_.size() != chunk_count)
    damaged("an index of " + std::to_string(connections_.size()) + " connections and " +
            std::to_string(chunks_.size()) + " chunks where the header says " +
            std::to_string(conn_count) + " and " + std::to_string(chunk_count));
  for (const auto& ci : chunks_)
    for (const auto& kv : ci.counts)
      if (!connection_index_.count(kv.first))
        damaged("a chunk info naming connection " + std::to_string(kv.first) + ", which the index lacks");
  std::stable_sort(chunks_.begin(), chunks_.end(),
                   [](const BagChunkInfo& a, const BagChunkInfo& b) { return a.position < b.position; });
}

std::uint64_t BagFile::messageCount(const std::string& topic) const
{
  std::uint64_t n = 0;
  for (const auto& ci : chunks_)
    for (const auto& kv : ci.counts)
      if (connections_[connection_index_.at(kv.first)].topic == topic)
        n += kv.second;
  return n;
}

std::int64_t BagFile::startNs() const
{
  std::int64_t t = 0;
  bool any = false;
  for (const auto& ci : chunks_)
    if (!ci.counts.empty())
    {
      t = any ? std::min(t, ci.start_ns) : ci.start_ns;
      any = true;
    }
  return t;
}

std::int64_t BagFile::endNs() const
{
  std::int64_t t = 0;
  bool any = false;
  for (const auto& ci : chunks_)
    if (!ci.counts.empty())
    {
      t = any ? std::max(t, ci.end_ns) : ci.end_ns;
      any = true;
    }
  return t;
}

void BagFile::forEachMessage(const std::set<std::string>& topics, const Visitor& visit) const
{
  std::set<std::uint32_t> wanted;
  for (const auto& c : connections_)
    if (topics.count(c.topic))
      wanted.insert(c.id);
  std::vector<std::uint8_t> plain;
  for (const auto& ci : chunks_)
  {
    if (std::none_of(ci.counts.begin(), ci.counts.end(),
                     [&wanted](const std::pair<const std::uint32_t, std::uint32_t>& kv) {
                       return wanted.count(kv.first) != 0;
                     }))
      continue;
    // the chunk record: header (op, compression, size), then its data
    const auto lengths = readAt(ci.position, 4, "a chunk");
    const std::uint64_t header_size = u32(lengths.data());
    const auto head = readAt(ci.position, 8 + header_size, "a chunk header");
    Record r;
    r.fields = parseFields(head.data() + 4, header_size, ci.position + 4);
    r.data_size = u32(head.data() + 4 + header_size);
    if (r.op(ci.position) != kChunk)
      damaged("a chunk info pointing at a record that is not a chunk" + at(ci.position));
    const std::string compression = r.field("compression", 0, ci.position);
    const std::uint32_t size = r.u32Field("size", ci.position);
    const std::uint64_t data_at = ci.position + 8 + header_size;
    const auto stored = readAt(data_at, r.data_size, "chunk data");
    if (compression == "none")
    {
      plain = stored;
    }
    else if (compression == "bz2" || compression == "lz4")
    {
      plain.assign(size, 0);
      unsigned int out_size = size;
      const int rc =
          compression == "bz2"
              ? BZ2_bzBuffToBuffDecompress(reinterpret_cast<char*>(plain.data()), &out_size,
                                           const_cast<char*>(reinterpret_cast<const char*>(stored.data())),
                                           static_cast<unsigned int>(stored.size()), 0, 0)
              : roslz4_buffToBuffDecompress(const_cast<char*>(reinterpret_cast<const char*>(stored.data())),
                                            static_cast<unsigned int>(stored.size()),
                                            reinterpret_cast<char*>(plain.data()), &out_size);
      if (rc != (compression == "bz2" ? BZ_OK : ROSLZ4_OK) || out_size != size)
        damaged("a " + compression + " chunk that does not decompress to its " +
                std::to_string(size) + " bytes" + at(ci.position));
    }
    else
    {
      throw BagFormatError("a ROS bag with chunks compressed none, bz2 or lz4",
                           "a chunk is compressed '" + compression + "'" + at(ci.position));
    }
    std::size_t offset = 0;
    while (offset < plain.size())
    {
      const Record m = parseRecord(plain.data(), plain.size(), offset, data_at);
      const std::uint8_t op = m.op(data_at + offset);
      if (op == kMessageData)
      {
        const std::uint32_t conn = m.u32Field("conn", data_at + offset);
        if (wanted.count(conn))
          visit(connections_[connection_index_.at(conn)], m.timeField("time", data_at + offset),
                m.data, m.data_size);
      }
      else if (op != kConnection)
      {
        damaged("a record of op " + std::to_string(op) + " inside a chunk" + at(ci.position));
      }
      offset = m.end;
    }
  }
}

void decodeTfMessage(const std::uint8_t* data, std::size_t size, std::vector<SerializedTransform>& out)
{
  out.clear();
  std::size_t i = 0;
  auto need = [&](std::size_t n) {
    if (n > size - i)
      throw std::runtime_error("it ends " + std::to_string(n - (size - i)) + " bytes short");
  };
  auto string = [&](std::string& s) {
    need(4);
    const std::uint32_t n = u32(data + i);
    i += 4;
    need(n);
    s.assign(reinterpret_cast<const char*>(data + i), n);
    i += n;
  };
  need(4);
  const std::uint32_t count = u32(data);
  i = 4;
  // each transform takes at least 12 + 4 + 4 + 56 bytes: bound the count before reserving
  if (count > (size - i) / 76)
    throw std::runtime_error(std::to_string(count) + " transforms cannot fit in " + std::to_string(size) +
                             " bytes");
  out.resize(count);
  for (auto& t : out)
  {
    need(12);
    t.sec = u32(data + i + 4);  // after the header's seq
    t.nsec = u32(data + i + 8);
    i += 12;
    string(t.parent);
    string(t.child);
    need(56);
    double v[7];
    std::memcpy(v, data + i, sizeof v);  // little endian doubles, as the machine's
    i += 56;
    std::copy(v, v + 3, t.translation);
    std::copy(v + 3, v + 7, t.rotation);
  }
  if (i != size)
    throw std::runtime_error(std::to_string(size - i) + " bytes left over");
}

}  // namespace subt_scoring
