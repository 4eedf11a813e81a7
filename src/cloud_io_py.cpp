// subt_scoring._cloud_io: LZF, the compression of PCD's DATA binary_compressed, for
// subt_scoring.maps.cloud_io. DARPA ships its survey clouds (tens of millions of points)
// that way; a byte loop of this kind is seconds in Python and milliseconds here.
//
//   lzf_decompress(data, size) -> numpy (size,) uint8: the stream `data` (any buffer)
//       decompressed; it must come to exactly `size` bytes
//   lzf_compress(data) -> bytes: `data` (any buffer) as an LZF stream
//   LzfError (subclass of ValueError): a stream that does not decompress to the stated
//       size; its message is one line saying where and why
//
// The LZF format (Marc Lehmann's liblzf, as PCL uses it), written here from its
// description: a stream is a sequence of runs, each starting with a control byte c.
//   c < 32: a literal run, the next c + 1 bytes copied as they are;
//   c >= 32: a back-reference: length field L = c >> 5 (1..7); L == 7 adds the next byte
//       to L; then the offset byte o; the run copies L + 2 bytes starting
//       ((c & 0x1f) << 8 | o) + 1 bytes back in the output, byte by byte (a run may
//       overlap the bytes it produces).
// So a back-reference reaches at most 8192 bytes back and copies 3..264 bytes.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;

namespace
{

struct LzfError : std::runtime_error
{
  explicit LzfError(const std::string& what) : std::runtime_error(what)
  {
  }
};

constexpr std::size_t kMaxLiteral = 32;     // a literal run's control byte is 0..31
constexpr std::size_t kMaxOffset = 8192;    // 13 bits of offset, stored minus one
constexpr std::size_t kMinMatch = 3;        // length field 1 is a copy of 3 bytes
constexpr std::size_t kMaxMatch = 7 + 255 + 2;

// Decompress in[0, in_size) into out[0, out_size); every read and write is checked
// first. Throws LzfError unless the stream ends exactly when out is full.
void decompress(const std::uint8_t* in, std::size_t in_size, std::uint8_t* out, std::size_t out_size)
{
  std::size_t ip = 0;
  std::size_t op = 0;
  while (ip < in_size)
  {
    const std::size_t run_at = ip;
    const unsigned ctrl = in[ip++];
    if (ctrl < 32)
    {
      const std::size_t n = ctrl + 1;
      if (n > in_size - ip)
        throw LzfError("a literal run of " + std::to_string(n) + " bytes at stream byte " +
                       std::to_string(run_at) + ", only " + std::to_string(in_size - ip) +
                       " bytes of stream left");
      if (n > out_size - op)
        throw LzfError("a literal run at stream byte " + std::to_string(run_at) + " goes past the stated size (" +
                       std::to_string(out_size) + " bytes)");
      std::memcpy(out + op, in + ip, n);
      ip += n;
      op += n;
      continue;
    }
    std::size_t len = ctrl >> 5;
    if (len == 7)
    {
      if (ip >= in_size)
        throw LzfError("a back-reference's length byte at stream byte " + std::to_string(run_at) +
                       ", the stream ends there");
      len += in[ip++];
    }
    if (ip >= in_size)
      throw LzfError("a back-reference's offset byte at stream byte " + std::to_string(run_at) +
                     ", the stream ends there");
    const std::size_t back = ((static_cast<std::size_t>(ctrl & 0x1f) << 8) | in[ip++]) + 1;
    len += 2;
    if (back > op)
      throw LzfError("a back-reference at stream byte " + std::to_string(run_at) + " to " + std::to_string(back) +
                     " bytes back, only " + std::to_string(op) + " bytes decompressed");
    if (len > out_size - op)
      throw LzfError("a back-reference at stream byte " + std::to_string(run_at) + " goes past the stated size (" +
                     std::to_string(out_size) + " bytes)");
    // byte by byte: source and destination overlap when back < len
    const std::uint8_t* ref = out + op - back;
    for (std::size_t i = 0; i < len; ++i)
      out[op + i] = ref[i];
    op += len;
  }
  if (op != out_size)
    throw LzfError("the stream ends after " + std::to_string(op) + " bytes of the stated " +
                   std::to_string(out_size));
}

// Greedy LZF: at each position, the last position whose next 3 bytes hashed the same
// (a table of 2^16) is the candidate match; a match of >= 3 bytes within 8192 bytes
// back is taken as long as it goes, anything else becomes literals.
std::vector<std::uint8_t> compress(const std::uint8_t* in, std::size_t n)
{
  std::vector<std::uint8_t> out;
  out.reserve(n + n / kMaxLiteral + 16);  // the worst case: all literals
  std::vector<std::int64_t> last(1 << 16, -1);
  std::size_t literal_start = 0;
  auto flush_literals = [&](std::size_t end) {
    while (literal_start < end)
    {
      const std::size_t k = std::min(kMaxLiteral, end - literal_start);
      out.push_back(static_cast<std::uint8_t>(k - 1));
      out.insert(out.end(), in + literal_start, in + literal_start + k);
      literal_start += k;
    }
  };
  std::size_t ip = 0;
  while (ip + kMinMatch <= n)
  {
    const std::uint32_t key = (static_cast<std::uint32_t>(in[ip]) << 16) | (in[ip + 1] << 8) | in[ip + 2];
    const std::uint32_t h = (key * 2654435761u) >> 16;
    const std::int64_t ref = last[h];
    last[h] = static_cast<std::int64_t>(ip);
    if (ref >= 0 && ip - static_cast<std::size_t>(ref) <= kMaxOffset &&
        std::memcmp(in + ref, in + ip, kMinMatch) == 0)
    {
      const std::size_t max_len = std::min(kMaxMatch, n - ip);
      std::size_t len = kMinMatch;
      while (len < max_len && in[ref + len] == in[ip + len])
        ++len;
      flush_literals(ip);
      const std::size_t off = ip - static_cast<std::size_t>(ref) - 1;
      const std::size_t field = len - 2;
      if (field < 7)
      {
        out.push_back(static_cast<std::uint8_t>((field << 5) | (off >> 8)));
      }
      else
      {
        out.push_back(static_cast<std::uint8_t>((7 << 5) | (off >> 8)));
        out.push_back(static_cast<std::uint8_t>(field - 7));
      }
      out.push_back(static_cast<std::uint8_t>(off & 0xff));
      ip += len;
      literal_start = ip;
    }
    else
    {
      ++ip;
    }
  }
  flush_literals(n);
  return out;
}

py::array_t<std::uint8_t> lzfDecompress(const py::buffer& data, py::ssize_t size)
{
  if (size < 0)
    throw LzfError("a stated size >= 0, got " + std::to_string(size));
  const py::buffer_info in = data.request();
  if (in.itemsize != 1 || in.ndim != 1 || in.strides[0] != 1)
    throw py::value_error("data must be a contiguous buffer of bytes");
  py::array_t<std::uint8_t> out(size);
  const auto* src = static_cast<const std::uint8_t*>(in.ptr);
  const auto n = static_cast<std::size_t>(in.size);
  std::uint8_t* dst = out.mutable_data();
  {
    py::gil_scoped_release release;
    decompress(src, n, dst, static_cast<std::size_t>(size));
  }
  return out;
}

py::bytes lzfCompress(const py::buffer& data)
{
  const py::buffer_info in = data.request();
  if (in.itemsize != 1 || in.ndim != 1 || in.strides[0] != 1)
    throw py::value_error("data must be a contiguous buffer of bytes");
  const auto* src = static_cast<const std::uint8_t*>(in.ptr);
  const auto n = static_cast<std::size_t>(in.size);
  std::vector<std::uint8_t> out;
  {
    py::gil_scoped_release release;
    out = compress(src, n);
  }
  return py::bytes(reinterpret_cast<const char*>(out.data()), out.size());
}

}  // namespace

PYBIND11_MODULE(_cloud_io, m)
{
  m.doc() = "LZF for PCD's DATA binary_compressed (subt_scoring.maps.cloud_io)";
  py::register_exception<LzfError>(m, "LzfError", PyExc_ValueError);
  m.def("lzf_decompress", &lzfDecompress, py::arg("data"), py::arg("size"),
        "The LZF stream `data` decompressed: a numpy uint8 array of exactly `size` bytes, or "
        "LzfError.");
  m.def("lzf_compress", &lzfCompress, py::arg("data"), "`data`'s bytes as an LZF stream (bytes).");
}
