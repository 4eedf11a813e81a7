// The bounds-checked ROS bag 2.0 reader of bag_reader.h.
#include <subt_scoring/bag_reader.h>

#include <bzlib.h>
#include <lz4frame.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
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
  std::vector<std::uint8_t> out;
  readAt(position, size, what, out);
  return out;
}

void BagFile::readAt(std::uint64_t position, std::uint64_t size, const char* what,
                     std::vector<std::uint8_t>& out) const
{
  if (position > file_size_ || size > file_size_ - position)
    damaged(std::string(what) + " past the end of the file" + at(position));
  out.resize(static_cast<std::size_t>(size));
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
  bytes_read_ += size;
  ++reads_;
}

BagFile::ReadStats BagFile::readStats() const
{
  ReadStats out;
  out.bytes = bytes_read_;
  out.reads = reads_;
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

// The wanted messages of a chunk, copied out of it: (connection, record time, bytes).
struct BagFile::LoadedChunk
{
  struct Message
  {
    std::uint32_t conn;
    std::int64_t time_ns;
    std::size_t offset, size;  // in bytes
  };
  std::vector<std::uint8_t> bytes;
  std::vector<Message> messages;
};

namespace
{

// Message records in [offset, offset + size) of a chunk's data, whose first byte is at
// file offset `where`; appends the wanted ones to `out`. Connection records are
// skipped, as rosbag writes them into chunks too.
void takeMessages(const std::uint8_t* data, std::size_t size, std::uint64_t where,
                  const std::set<std::uint32_t>& wanted, BagFile::LoadedChunk& out)
{
  std::size_t offset = 0;
  while (offset < size)
  {
    const Record m = parseRecord(data, size, offset, where);
    const std::uint8_t op = m.op(where + offset);
    if (op == kMessageData)
    {
      const std::uint32_t conn = m.u32Field("conn", where + offset);
      if (wanted.count(conn))
      {
        out.messages.push_back({conn, m.timeField("time", where + offset), out.bytes.size(), m.data_size});
        out.bytes.insert(out.bytes.end(), m.data, m.data + m.data_size);
      }
    }
    else if (op != kConnection)
    {
      damaged("a record of op " + std::to_string(op) + " inside a chunk" + at(where + offset));
    }
    offset = m.end;
  }
}

// Wanted records closer than this are read together, the bytes between them with them.
const std::uint32_t kMergeGap = 16 * 1024;

}  // namespace

// The IndexData records after a chunk (at `index_at`), one per connection in it, as
// (offset, connection, time) entries sorted by offset; each checked against the chunk
// info's counts and the chunk's size.
std::vector<BagFile::IndexEntry> BagFile::readChunkIndex(const BagChunkInfo& ci, std::uint64_t index_at,
                                                         std::uint32_t chunk_size) const
{
  // a first guess of their size (rosbag's headers are 47 bytes), more if it was short
  std::uint64_t guess = 0;
  for (const auto& kv : ci.counts)
    guess += 64 + 12 * std::uint64_t(kv.second);
  std::vector<std::uint8_t> block;
  auto whole = [&block](std::size_t offset) {  // the record at offset lies within block
    if (block.size() - offset < 4)
      return false;
    const std::uint64_t header = u32(block.data() + offset);
    if (block.size() - offset - 4 < header + 4)
      return false;
    return block.size() - offset - 8 - header >= u32(block.data() + offset + 4 + header);
  };
  for (;;)
  {
    if (index_at > file_size_)
      damaged("a chunk's index past the end of the file" + at(ci.position));
    readAt(index_at, std::min(guess, file_size_ - index_at), "a chunk's index", block);
    std::vector<IndexEntry> entries;
    std::set<std::uint32_t> seen;
    std::size_t offset = 0;
    bool more = false;
    for (std::size_t n = 0; n < ci.counts.size() && !more; ++n)
    {
      if (!whole(offset) && block.size() < file_size_ - index_at)
      {
        more = true;
        break;
      }
      const std::uint64_t where = index_at + offset;
      const Record x = parseRecord(block.data(), block.size(), offset, index_at);
      if (x.op(where) != kIndexData)
        damaged("a record of op " + std::to_string(x.op(where)) + " where a chunk's index was" + at(where));
      const std::uint32_t version = x.u32Field("ver", where);
      if (version != 1)
        damaged("an index record of version " + std::to_string(version) + at(where));
      const std::uint32_t conn = x.u32Field("conn", where);
      const std::uint32_t count = x.u32Field("count", where);
      const auto listed = ci.counts.find(conn);
      if (listed == ci.counts.end() || !seen.insert(conn).second || listed->second != count ||
          std::uint64_t(count) * 12 != x.data_size)
        damaged("an index record of " + std::to_string(count) + " messages of connection " +
                std::to_string(conn) + ", which the chunk info does not list so" + at(where));
      for (std::uint32_t e = 0; e < count; ++e)
      {
        const std::uint8_t* p = x.data + 12 * e;
        const std::uint32_t message_at = u32(p + 8);
        if (message_at >= chunk_size)
          damaged("an index entry pointing past its chunk" + at(where));
        entries.push_back({message_at, conn, timeNs(p)});
      }
      offset = x.end;
    }
    if (!more)
    {
      std::stable_sort(entries.begin(), entries.end(),
                       [](const IndexEntry& a, const IndexEntry& b) { return a.offset < b.offset; });
      return entries;
    }
    guess = std::max<std::uint64_t>(2 * guess, guess + 4096);
  }
}

namespace
{

// Wanted message records of a chunk, neighbours merged: [begin, end) of its data and
// how many wanted messages the index puts there. Every record ends where the next
// indexed one starts (or the chunk ends): connection records between are inside.
struct Span
{
  std::uint32_t begin, end;
  std::size_t messages;
};

std::vector<Span> wantedSpans(const std::vector<BagFile::IndexEntry>& entries,
                              const std::set<std::uint32_t>& wanted, std::uint32_t chunk_size)
{
  auto extent_end = [&](std::size_t k) { return k + 1 < entries.size() ? entries[k + 1].offset : chunk_size; };
  auto is_wanted = [&](std::size_t k) { return wanted.count(entries[k].conn) != 0; };
  std::vector<Span> spans;
  std::size_t k = 0;
  while (k < entries.size())
  {
    if (!is_wanted(k))
    {
      ++k;
      continue;
    }
    Span span{entries[k].offset, extent_end(k), 1};
    ++k;
    for (;;)
    {
      std::size_t w = k;
      while (w < entries.size() && !is_wanted(w))
        ++w;
      if (w == entries.size() || entries[w].offset - span.end > kMergeGap)
        break;
      span.end = extent_end(w);
      ++span.messages;
      k = w + 1;
    }
    spans.push_back(span);
  }
  return spans;
}

}  // namespace

BagFile::LoadedChunk BagFile::loadChunk(const BagChunkInfo& ci, const std::set<std::uint32_t>& wanted) const
{
  // the chunk record's header (op, compression, size) and its data length, read with
  // enough bytes after it for rosbag's usual header in one go
  std::vector<std::uint8_t> head;
  readAt(ci.position, std::min<std::uint64_t>(128, file_size_ - std::min(file_size_, ci.position)),
         "a chunk", head);
  if (head.size() < 4)
    damaged("a chunk cut short" + at(ci.position));
  const std::uint64_t header_size = u32(head.data());
  if (head.size() < 8 + header_size)
    readAt(ci.position, 8 + header_size, "a chunk header", head);
  Record r;
  r.fields = parseFields(head.data() + 4, header_size, ci.position + 4);
  r.data_size = u32(head.data() + 4 + header_size);
  if (r.op(ci.position) != kChunk)
    damaged("a chunk info pointing at a record that is not a chunk" + at(ci.position));
  const std::string compression = r.field("compression", 0, ci.position);
  const std::uint32_t size = r.u32Field("size", ci.position);
  const std::uint64_t data_at = ci.position + 8 + header_size;
  if (compression != "none" && compression != "bz2" && compression != "lz4")
    throw BagFormatError("a ROS bag with chunks compressed none, bz2 or lz4",
                         "a chunk is compressed '" + compression + "'" + at(ci.position));
  if (compression == "none" && size != r.data_size)
    damaged("an uncompressed chunk of " + std::to_string(r.data_size) + " bytes that says " +
            std::to_string(size) + at(ci.position));
  if (data_at > file_size_ || r.data_size > file_size_ - data_at)
    damaged("chunk data past the end of the file" + at(ci.position));

  const std::vector<Span> spans = wantedSpans(readChunkIndex(ci, data_at + r.data_size, size), wanted, size);
  LoadedChunk out;
  std::size_t expected = 0;
  if (compression == "none")
  {
    // one small read per span: the rest of the chunk is never read
    std::vector<std::uint8_t> span;
    for (const Span& s : spans)
    {
      readAt(data_at + s.begin, s.end - s.begin, "a message record", span);
      takeMessages(span.data(), span.size(), data_at + s.begin, wanted, out);
      expected += s.messages;
    }
  }
  else if (!spans.empty())
  {
    const std::vector<std::uint8_t> plain =
        decompressPrefix(compression, ci.position, data_at, r.data_size, size, spans.back().end);
    for (const Span& s : spans)
    {
      takeMessages(plain.data() + s.begin, s.end - s.begin, data_at + s.begin, wanted, out);
      expected += s.messages;
    }
  }
  if (out.messages.size() != expected)
    damaged("a chunk whose index lists " + std::to_string(expected) + " wanted messages where " +
            std::to_string(out.messages.size()) + " are" + at(ci.position));
  return out;
}

// The first `need` bytes (at least) of a compressed chunk's `size`, the stored bytes
// read and decompressed a piece at a time until they are out: bz2 and lz4 streams
// come out block by block, and the wanted messages of a real robot's chunk usually
// precede the big one (a cloud, an image) that closed it.
std::vector<std::uint8_t> BagFile::decompressPrefix(const std::string& compression, std::uint64_t chunk_at,
                                                    std::uint64_t data_at, std::uint32_t stored_size,
                                                    std::uint32_t size, std::uint32_t need) const
{
  // a whole 1 MB lz4 block (rosbag's) and its headers in one read: smaller pieces made
  // a cold read of a heavy lz4 bag as slow as reading it whole
  const std::uint32_t kPiece = (1 << 20) + 64 * 1024;
  std::vector<std::uint8_t> plain(size), piece;
  std::uint64_t fed = 0, out = 0;
  bool ended = false, failed = false;
  std::string lz4_error;  // liblz4's name for what it found wrong
  // Feeds the stored bytes to `step(piece, n) -> bytes out so far, or -1 on damage` until
  // `need` bytes are out or the stored bytes end; `ended` is set by the step at the
  // stream's end.
  auto pump = [&](const std::function<long long(std::uint8_t*, std::uint32_t)>& step) {
    while (out < need && fed < stored_size && !ended)
    {
      const std::uint32_t n = std::min<std::uint64_t>(kPiece, stored_size - fed);
      readAt(data_at + fed, n, "chunk data", piece);
      fed += n;
      const long long got = step(piece.data(), n);
      if (got < 0)
      {
        failed = true;
        return;
      }
      out = static_cast<std::uint64_t>(got);
    }
  };
  if (compression == "bz2")
  {
    bz_stream z{};
    if (BZ2_bzDecompressInit(&z, 0, 0) != BZ_OK)
      throw std::runtime_error("bz2 cannot start decompressing");
    z.next_out = reinterpret_cast<char*>(plain.data());
    z.avail_out = size;
    try
    {
      pump([&](std::uint8_t* p, std::uint32_t n) -> long long {
        z.next_in = reinterpret_cast<char*>(p);
        z.avail_in = n;
        while (z.avail_in > 0 && z.avail_out > 0 && !ended)
        {
          const unsigned int before = z.avail_in + z.avail_out;
          const int rc = BZ2_bzDecompress(&z);
          ended = rc == BZ_STREAM_END;
          // an error, or no progress: never loop on a damaged stream
          if ((rc != BZ_OK && !ended) || (rc == BZ_OK && z.avail_in + z.avail_out == before))
            return -1;
        }
        return size - z.avail_out;
      });
    }
    catch (...)
    {
      BZ2_bzDecompressEnd(&z);
      throw;
    }
    BZ2_bzDecompressEnd(&z);
  }
  else
  {
    // rosbag's lz4 chunks are LZ4 frames (roslz4 writes the standard frame format)
    LZ4F_dctx* z = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&z, LZ4F_VERSION)))
      throw std::runtime_error("lz4 cannot start decompressing");
    try
    {
      pump([&](std::uint8_t* p, std::uint32_t n) -> long long {
        std::size_t used = 0;
        while (used < n && !ended)
        {
          std::size_t in = n - used, room = size - out;
          const std::size_t rc = LZ4F_decompress(z, plain.data() + out, &room, p + used, &in, nullptr);
          if (LZ4F_isError(rc))
          {
            lz4_error = LZ4F_getErrorName(rc);
            return -1;
          }
          used += in;
          out += room;
          ended = rc == 0;  // the frame's end (and its checksum) read
          if (in == 0 && room == 0)
            return -1;  // no progress: more output than the chunk's size
        }
        return static_cast<long long>(out);
      });
    }
    catch (...)
    {
      LZ4F_freeDecompressionContext(z);
      throw;
    }
    LZ4F_freeDecompressionContext(z);
  }
  // read to the end, the stream must have ended exactly there
  if (failed || out < need || (fed == stored_size && (!ended || out != size)))
    damaged("a " + compression + " chunk that does not decompress to its " + std::to_string(size) + " bytes" +
            (lz4_error.empty() ? std::string() : " (lz4: " + lz4_error + ")") + at(chunk_at));
  return plain;
}

void BagFile::forEachMessage(const std::set<std::string>& topics, const Visitor& visit) const
{
  std::set<std::uint32_t> wanted;
  for (const auto& c : connections_)
    if (topics.count(c.topic))
      wanted.insert(c.id);
  std::vector<const BagChunkInfo*> todo;
  for (const auto& ci : chunks_)
    if (std::any_of(ci.counts.begin(), ci.counts.end(),
                    [&wanted](const std::pair<const std::uint32_t, std::uint32_t>& kv) {
                      return wanted.count(kv.first) != 0;
                    }))
      todo.push_back(&ci);
  auto deliver = [&](const LoadedChunk& chunk) {
    for (const auto& m : chunk.messages)
      visit(connections_[connection_index_.at(m.conn)], m.time_ns, chunk.bytes.data() + m.offset, m.size);
  };

  // Several chunks, more than one core: two threads load chunks ahead (read, decompress,
  // copy out the wanted messages), at most kAhead beyond the one being delivered, so
  // memory stays a few chunks whatever the bag's size.
  const std::size_t kAhead = 4, kWorkers = 2;
  if (todo.size() < 4 || std::thread::hardware_concurrency() < 2)
  {
    for (const BagChunkInfo* ci : todo)
      deliver(loadChunk(*ci, wanted));
    return;
  }
  struct Slot
  {
    bool done = false;
    LoadedChunk chunk;
    std::exception_ptr error;
  };
  std::vector<Slot> slots(todo.size());
  std::mutex mutex;
  std::condition_variable changed;
  std::size_t next = 0, delivered = 0;
  bool stop = false;
  auto work = [&] {
    for (;;)
    {
      std::size_t k;
      {
        std::unique_lock<std::mutex> lock(mutex);
        changed.wait(lock, [&] { return stop || next >= todo.size() || next < delivered + kAhead; });
        if (stop || next >= todo.size())
          return;
        k = next++;
      }
      Slot s;
      try
      {
        s.chunk = loadChunk(*todo[k], wanted);
      }
      catch (...)
      {
        s.error = std::current_exception();
      }
      {
        std::lock_guard<std::mutex> lock(mutex);
        slots[k] = std::move(s);
        slots[k].done = true;
      }
      changed.notify_all();
    }
  };
  std::vector<std::thread> workers;
  // stops and joins the workers however the delivery ends (a damaged chunk, the
  // visitor's exception)
  struct Join
  {
    std::vector<std::thread>& workers;
    std::mutex& mutex;
    std::condition_variable& changed;
    bool& stop;
    ~Join()
    {
      {
        std::lock_guard<std::mutex> lock(mutex);
        stop = true;
      }
      changed.notify_all();
      for (auto& t : workers)
        t.join();
    }
  } join{workers, mutex, changed, stop};
  for (std::size_t w = 0; w < kWorkers; ++w)
    workers.emplace_back(work);
  for (std::size_t k = 0; k < todo.size(); ++k)
  {
    Slot s;
    {
      std::unique_lock<std::mutex> lock(mutex);
      changed.wait(lock, [&] { return slots[k].done; });
      s = std::move(slots[k]);
      slots[k] = Slot();
      delivered = k + 1;
    }
    changed.notify_all();
    if (s.error)
      std::rethrow_exception(s.error);
    deliver(s.chunk);
  }
}

// ---------------------------------------------------------------- writing lz4 chunks

namespace
{
LZ4F_preferences_t roslz4Preferences()
{
  LZ4F_preferences_t p;
  std::memset(&p, 0, sizeof p);
  p.frameInfo.blockSizeID = LZ4F_max1MB;
  p.frameInfo.blockMode = LZ4F_blockIndependent;
  p.frameInfo.contentChecksumFlag = LZ4F_contentChecksumEnabled;
  p.frameInfo.frameType = LZ4F_frame;
  p.frameInfo.blockChecksumFlag = LZ4F_noBlockChecksum;
  p.compressionLevel = 0;  // LZ4_compress_default's
  p.autoFlush = 0;         // whole blocks only
  return p;
}

void lz4Check(std::size_t rc, const char* what)
{
  if (LZ4F_isError(rc))
    throw std::runtime_error(std::string("lz4 cannot ") + what + ": " + LZ4F_getErrorName(rc));
}
}  // namespace

Lz4FrameWriter::Lz4FrameWriter() : context_(nullptr)
{
  LZ4F_cctx* c = nullptr;
  lz4Check(LZ4F_createCompressionContext(&c, LZ4F_VERSION), "start compressing");
  context_ = c;
}

Lz4FrameWriter::~Lz4FrameWriter()
{
  LZ4F_freeCompressionContext(static_cast<LZ4F_cctx*>(context_));
}

std::string Lz4FrameWriter::begin()
{
  const LZ4F_preferences_t p = roslz4Preferences();
  std::string out(LZ4F_HEADER_SIZE_MAX, '\0');
  const std::size_t n = LZ4F_compressBegin(static_cast<LZ4F_cctx*>(context_), &out[0], out.size(), &p);
  lz4Check(n, "write a frame header");
  out.resize(n);
  started_ = true;
  return out;
}

std::string Lz4FrameWriter::compress(const std::uint8_t* data, std::size_t size)
{
  if (finished_)
    throw std::runtime_error("lz4: the frame is finished");
  std::string out = started_ ? std::string() : begin();
  if (size == 0)
    return out;
  const LZ4F_preferences_t p = roslz4Preferences();
  const std::size_t head = out.size();
  out.resize(head + LZ4F_compressBound(size, &p));
  const std::size_t n =
      LZ4F_compressUpdate(static_cast<LZ4F_cctx*>(context_), &out[head], out.size() - head, data, size, nullptr);
  lz4Check(n, "compress");
  out.resize(head + n);
  return out;
}

std::string Lz4FrameWriter::finish()
{
  if (finished_)
    return std::string();
  std::string out = started_ ? std::string() : begin();
  const LZ4F_preferences_t p = roslz4Preferences();
  const std::size_t head = out.size();
  out.resize(head + LZ4F_compressBound(0, &p));
  const std::size_t n = LZ4F_compressEnd(static_cast<LZ4F_cctx*>(context_), &out[head], out.size() - head, nullptr);
  lz4Check(n, "end a frame");
  out.resize(head + n);
  finished_ = true;
  return out;
}

}  // namespace subt_scoring
