// The TFMessage decoders of tf_message.h.
#include <subt_scoring/tf_message.h>

#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace subt_scoring
{
namespace
{

// A cursor over [data, data + size) that refuses to step past the end.
class Bytes
{
public:
  Bytes(const std::uint8_t* data, std::size_t size, bool big_endian = false)
    : data_(data), size_(size), swap_(big_endian)
  {
  }

  std::size_t at() const { return i_; }
  std::size_t left() const { return size_ - i_; }
  void need(std::size_t n) const
  {
    if (n > size_ - i_)
      throw std::runtime_error("it ends " + std::to_string(n - (size_ - i_)) + " bytes short");
  }
  // CDR: skip the padding that aligns the next value to `n` bytes from `origin`
  void align(std::size_t n, std::size_t origin)
  {
    const std::size_t pad = (n - (i_ - origin) % n) % n;
    need(pad);
    i_ += pad;
  }
  std::uint32_t u32()
  {
    need(4);
    std::uint8_t b[4];
    copy(b, 4);
    return std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 | std::uint32_t(b[2]) << 16 |
           std::uint32_t(b[3]) << 24;
  }
  double f64()
  {
    need(8);
    std::uint8_t b[8];
    copy(b, 8);
    double v;
    std::memcpy(&v, b, sizeof v);  // IEEE 754, little endian as the machine's
    return v;
  }
  void string(std::string& s, std::size_t n)
  {
    need(n);
    s.assign(reinterpret_cast<const char*>(data_ + i_), n);
    i_ += n;
  }
  void skip(std::size_t n)
  {
    need(n);
    i_ += n;
  }

private:
  // the next n bytes, little endian first
  void copy(std::uint8_t* b, std::size_t n)
  {
    if (swap_)
      for (std::size_t k = 0; k < n; ++k)
        b[k] = data_[i_ + n - 1 - k];
    else
      std::memcpy(b, data_ + i_, n);
    i_ += n;
  }

  const std::uint8_t* data_;
  std::size_t size_;
  bool swap_;
  std::size_t i_ = 0;
};

// Bound a transform count by the bytes left before reserving for it.
void checkCount(std::uint32_t count, std::size_t left, std::size_t min_size, std::size_t size)
{
  if (count > left / min_size)
    throw std::runtime_error(std::to_string(count) + " transforms cannot fit in " + std::to_string(size) +
                             " bytes");
}

}  // namespace

void decodeTfMessage(const std::uint8_t* data, std::size_t size, std::vector<SerializedTransform>& out)
{
  out.clear();
  Bytes in(data, size);
  const std::uint32_t count = in.u32();
  // each transform takes at least 12 + 4 + 4 + 56 bytes
  checkCount(count, in.left(), 76, size);
  out.resize(count);
  for (auto& t : out)
  {
    in.skip(4);  // the header's seq
    t.sec = in.u32();
    t.nsec = in.u32();
    in.string(t.parent, in.u32());
    in.string(t.child, in.u32());
    for (double& v : t.translation)
      v = in.f64();
    for (double& v : t.rotation)
      v = in.f64();
  }
  if (in.left() != 0)
    throw std::runtime_error(std::to_string(in.left()) + " bytes left over");
}

void decodeTfMessageCdr(const std::uint8_t* data, std::size_t size, std::vector<SerializedTransform>& out)
{
  out.clear();
  if (size < 4)
    throw std::runtime_error("it has no CDR encapsulation header");
  // representation identifier (big endian), then two bytes of options
  const unsigned kind = unsigned(data[0]) << 8 | data[1];
  std::size_t max_align = 8;
  bool big_endian = false;
  switch (kind)
  {
    case 0x0000: big_endian = true; break;                    // CDR_BE
    case 0x0001: break;                                       // CDR_LE
    case 0x0006: big_endian = true; max_align = 4; break;     // CDR2_BE
    case 0x0007: max_align = 4; break;                        // CDR2_LE
    default:
      throw std::runtime_error("its encapsulation is 0x" + [kind] {
        char b[8];
        std::snprintf(b, sizeof b, "%04x", kind);
        return std::string(b);
      }() + ", not plain CDR (0x0000, 0x0001, 0x0006 or 0x0007)");
  }
  Bytes in(data, size, big_endian);
  in.skip(4);
  const std::size_t origin = 4;
  auto string = [&](std::string& s) {
    in.align(4, origin);
    const std::uint32_t n = in.u32();
    in.string(s, n);
    if (n == 0)
      return;  // some writers give an empty string no terminator
    if (s.back() != '\0')
      throw std::runtime_error("a string without its terminating NUL at byte " + std::to_string(in.at()));
    s.pop_back();
  };
  in.align(4, origin);
  const std::uint32_t count = in.u32();
  // each transform takes at least 4 + 4 + 4 + 4 + 56 bytes
  checkCount(count, in.left(), 72, size);
  out.resize(count);
  for (auto& t : out)
  {
    in.align(4, origin);
    const std::uint32_t sec = in.u32();
    if (sec & 0x80000000u)
      throw std::runtime_error("a stamp before 1970 (sec " + std::to_string(std::int32_t(sec)) + ")");
    t.sec = sec;
    t.nsec = in.u32();
    string(t.parent);
    string(t.child);
    in.align(max_align, origin);
    for (double& v : t.translation)
      v = in.f64();
    for (double& v : t.rotation)
      v = in.f64();
  }
  // a writer may pad the message to a multiple of 4 (or 8) bytes
  if (in.left() >= max_align)
    throw std::runtime_error(std::to_string(in.left()) + " bytes left over");
}

}  // namespace subt_scoring
