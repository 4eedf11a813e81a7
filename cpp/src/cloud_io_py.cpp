// subt_scoring._cloud_io: LZF, the compression of PCD's DATA binary_compressed, for
// subt_scoring.maps.cloud_io. DARPA ships its survey clouds (tens of millions of points)
// that way; a byte loop of this kind is seconds in Python and milliseconds here. And the
// voxel filter's grouping for subt_scoring.maps.metrics (voxel_filter, VoxelGrid): a
// radix sort of the points' voxel keys (10 M points: 0.8 s, numpy's sort and bincounts 6 s).
//
//   lzf_decompress(data, size) -> numpy (size,) uint8: the stream `data` (any buffer)
//       decompressed; it must come to exactly `size` bytes
//   lzf_compress(data) -> bytes: `data` (any buffer) as an LZF stream
//   LzfError (subclass of ValueError): a stream that does not decompress to the stated
//       size; its message is one line saying where and why
//   voxel_sums(points, leaf, block, cells) -> (cells, sums, counts): the occupied voxels
//       of the (N, 3) float64 `points`, cell (i, j, k) = floor(p * (1 / leaf)), sorted by
//       voxel key: the block floor((i, j, k) / block) first, then (i, j, k), each
//       lexicographic. cells (M, 3) int64 (None unless `cells`), sums (M, 3) float64 (each
//       +0.0 plus the voxel's coordinates in input order, as np.bincount's weights),
//       counts (M,) int64. VoxelRangeError when a cell reaches 2^50 in a column
//       without NaN, else ValueError for a NaN coordinate
//   voxel_merge(cells_a, sums_a, counts_a, cells_b, sums_b, counts_b, block) -> (cells,
//       sums, counts): two such sets of voxels (each sorted by key, with cells) as one,
//       sorted by key; a voxel in both has the sum (+0.0 + sum_a) + sum_b
//   VoxelRangeError (subclass of ValueError): coordinates too large for the leaf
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
#include <cmath>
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

// ---------------------------------------------------------------- voxel grid
// subt_scoring.maps.metrics's voxel filter: cell (i, j, k) = floor(p * (1 / leaf)) of each
// point, the voxels sorted by key (block floor((i, j, k) / B) first, then (i, j, k), both
// lexicographic), per voxel the sum of its points' coordinates and their count. Each sum
// starts at +0.0 and adds the voxel's points one by one in input order (as np.bincount
// with weights does), so its bits do not depend on the processor: no FMA can apply
// (a product is never added to; the module is compiled with -ffp-contract=off anyway)
// and the additions are not reordered (no -ffast-math).

struct VoxelRangeError : std::runtime_error
{
  explicit VoxelRangeError(const std::string& what) : std::runtime_error(what)
  {
  }
};

constexpr double kMaxCell = 1125899906842624.0;  // 2^50: |cell| must stay below it

// floor(a / b) for b > 0
inline std::int64_t floorDiv(std::int64_t a, std::int64_t b)
{
  const std::int64_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

using PointsView = py::detail::unchecked_reference<double, 2>;

inline double cellOf(const PointsView& p, std::size_t i, int c, double inv)
{
  return std::floor(p(static_cast<py::ssize_t>(i), c) * inv);
}

// The key order of two voxels: their blocks, then their cells.
inline bool voxelLess(const std::int64_t* a, const std::int64_t* b, std::int64_t block)
{
  for (int c = 0; c < 3; ++c)
  {
    const std::int64_t ba = floorDiv(a[c], block);
    const std::int64_t bb = floorDiv(b[c], block);
    if (ba != bb)
      return ba < bb;
  }
  for (int c = 0; c < 3; ++c)
    if (a[c] != b[c])
      return a[c] < b[c];
  return false;
}

// acc *= f, false when the product would exceed 2^64 - 1
inline bool mulFits(std::uint64_t& acc, std::uint64_t f)
{
  if (f != 0 && acc > UINT64_MAX / f)
    return false;
  acc *= f;
  return true;
}

// Stable LSD radix sort of (key, idx) by the low `bits` bits of key (key < 2^bits):
// digits of at most 11 bits, a digit every key shares skipped.
void radixSort(std::vector<std::uint64_t>& key, std::vector<std::uint32_t>& idx, unsigned bits)
{
  const std::size_t n = key.size();
  if (bits == 0 || n < 2)
    return;
  const unsigned passes = (bits + 10) / 11;
  const unsigned width = (bits + passes - 1) / passes;
  const std::size_t buckets = std::size_t(1) << width;
  const std::uint64_t mask = buckets - 1;
  std::vector<std::size_t> hist(passes * buckets, 0);
  for (std::size_t i = 0; i < n; ++i)
    for (unsigned d = 0; d < passes; ++d)
      ++hist[d * buckets + ((key[i] >> (d * width)) & mask)];
  std::vector<std::uint64_t> key2(n);
  std::vector<std::uint32_t> idx2(n);
  for (unsigned d = 0; d < passes; ++d)
  {
    std::size_t* h = hist.data() + d * buckets;
    if (*std::max_element(h, h + buckets) == n)
      continue;
    std::size_t at = 0;
    for (std::size_t b = 0; b < buckets; ++b)
    {
      const std::size_t count = h[b];
      h[b] = at;
      at += count;
    }
    const unsigned shift = d * width;
    for (std::size_t i = 0; i < n; ++i)
    {
      const std::size_t to = h[(key[i] >> shift) & mask]++;
      key2[to] = key[i];
      idx2[to] = idx[i];
    }
    key.swap(key2);
    idx.swap(idx2);
  }
}

struct VoxelSums
{
  std::vector<std::int64_t> cells;  // (M, 3), when asked for
  std::vector<double> sums;         // (M, 3)
  std::vector<std::int64_t> counts;
};

// The voxels of points sorted by key into out, from `order` (the point indices sorted
// by voxel, each voxel's points in input order) and same(t) (true when order[t] is in
// the voxel of order[t - 1]).
template <class Same>
void reduceRuns(const PointsView& p, double inv, const std::uint32_t* order, std::size_t n, Same same,
                bool with_cells, VoxelSums& out)
{
  std::size_t m = n ? 1 : 0;
  for (std::size_t t = 1; t < n; ++t)
    m += same(t) ? 0 : 1;
  out.sums.assign(3 * m, 0.0);
  out.counts.assign(m, 0);
  if (with_cells)
    out.cells.resize(3 * m);
  std::size_t v = 0;
  constexpr std::size_t kAhead = 16;  // points read in sorted order are scattered in memory
  for (std::size_t t = 0; t < n; ++t)
  {
    if (t + kAhead < n)
    {
      const auto ahead = static_cast<py::ssize_t>(order[t + kAhead]);
      __builtin_prefetch(&p(ahead, 0));
      __builtin_prefetch(&p(ahead, 2));
    }
    if (t > 0 && !same(t))
      ++v;
    const std::size_t i = order[t];
    if (with_cells && out.counts[v] == 0)
      for (int c = 0; c < 3; ++c)
        out.cells[3 * v + c] = static_cast<std::int64_t>(cellOf(p, i, c, inv));
    for (int c = 0; c < 3; ++c)
      out.sums[3 * v + c] += p(static_cast<py::ssize_t>(i), c);
    ++out.counts[v];
  }
}

VoxelSums voxelSumsOf(const PointsView& p, double leaf, std::int64_t block, bool with_cells)
{
  const std::size_t n = static_cast<std::size_t>(p.shape(0));
  if (n > UINT32_MAX)
    throw std::length_error("voxel filter: more than 2^32 - 1 points at once");
  const double inv = 1.0 / leaf;
  // the cells' range per column (a NaN cell is a NaN coordinate, or 0 * inf)
  double lo[3], hi[3];
  bool nan[3] = {false, false, false};
  for (int c = 0; c < 3; ++c)
  {
    lo[c] = HUGE_VAL;
    hi[c] = -HUGE_VAL;
  }
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c)
    {
      const double x = cellOf(p, i, c, inv);
      if (std::isnan(x))
        nan[c] = true;
      lo[c] = std::min(lo[c], x);
      hi[c] = std::max(hi[c], x);
    }
  // as metrics.py did with numpy: a column without NaN whose cells reach 2^50 is the
  // range error; else a NaN anywhere is a ValueError
  for (int c = 0; c < 3; ++c)
    if (n && !nan[c] && std::max(-lo[c], hi[c]) >= kMaxCell)
      throw VoxelRangeError("voxel filter: coordinates too large for the leaf");
  for (int c = 0; c < 3; ++c)
    if (nan[c])
      throw py::value_error("voxel filter: a NaN coordinate");

  VoxelSums out;
  if (n == 0)
    return out;
  // blocks of at least 2^50 voxels are 0 or -1 for every cell, as a block of 2^50
  const std::int64_t b = std::min<std::int64_t>(block, static_cast<std::int64_t>(kMaxCell));
  std::int64_t blo[3];
  std::uint64_t dims[3];
  std::uint64_t range = 1;
  bool packs = true;
  for (int c = 0; c < 3; ++c)
  {
    blo[c] = floorDiv(static_cast<std::int64_t>(lo[c]), b);
    dims[c] = static_cast<std::uint64_t>(floorDiv(static_cast<std::int64_t>(hi[c]), b) - blo[c] + 1);
    packs = packs && mulFits(range, dims[c]);
  }
  for (int c = 0; c < 3; ++c)
    packs = packs && mulFits(range, static_cast<std::uint64_t>(b));

  if (packs)
  {
    // one integer key per point: ((block0 * dims1 + block1) * dims2 + block2) * B^3 +
    // (r0 * B + r1) * B + r2 (blocks from their minimum, r = cell - B * block), < range
    std::vector<std::uint64_t> key(n);
    std::vector<std::uint32_t> idx(n);
    const std::uint64_t ub = static_cast<std::uint64_t>(b);
    for (std::size_t i = 0; i < n; ++i)
    {
      std::uint64_t outer = 0, inner = 0;
      for (int c = 0; c < 3; ++c)
      {
        const auto cell = static_cast<std::int64_t>(cellOf(p, i, c, inv));
        const std::int64_t blk = floorDiv(cell, b);
        outer = outer * dims[c] + static_cast<std::uint64_t>(blk - blo[c]);
        inner = inner * ub + static_cast<std::uint64_t>(cell - blk * b);
      }
      key[i] = outer * ub * ub * ub + inner;
      idx[i] = static_cast<std::uint32_t>(i);
    }
    unsigned bits = 0;
    while (bits < 64 && ((range - 1) >> bits) != 0)
      ++bits;
    radixSort(key, idx, bits);
    const std::uint64_t* k = key.data();
    reduceRuns(p, inv, idx.data(), n, [k](std::size_t t) { return k[t] == k[t - 1]; }, with_cells, out);
    return out;
  }
  // too far apart for one 64-bit key: the points sorted by (voxel, index)
  struct Entry
  {
    std::int64_t cell[3];
    std::uint32_t index;
  };
  std::vector<Entry> entries(n);
  for (std::size_t i = 0; i < n; ++i)
  {
    for (int c = 0; c < 3; ++c)
      entries[i].cell[c] = static_cast<std::int64_t>(cellOf(p, i, c, inv));
    entries[i].index = static_cast<std::uint32_t>(i);
  }
  std::sort(entries.begin(), entries.end(), [b](const Entry& x, const Entry& y) {
    if (voxelLess(x.cell, y.cell, b))
      return true;
    if (voxelLess(y.cell, x.cell, b))
      return false;
    return x.index < y.index;
  });
  std::vector<std::uint32_t> order(n);
  for (std::size_t t = 0; t < n; ++t)
    order[t] = entries[t].index;
  const Entry* e = entries.data();
  reduceRuns(p, inv, order.data(), n,
             [e](std::size_t t) {
               return e[t].cell[0] == e[t - 1].cell[0] && e[t].cell[1] == e[t - 1].cell[1] &&
                      e[t].cell[2] == e[t - 1].cell[2];
             },
             with_cells, out);
  return out;
}

// v as a numpy array of `rows` (x `cols`, unless 0) that owns its memory (no copy)
template <class T>
py::array_t<T> toArray(std::vector<T>&& v, std::size_t rows, std::size_t cols)
{
  std::vector<py::ssize_t> shape = {static_cast<py::ssize_t>(rows)};
  if (cols)
    shape.push_back(static_cast<py::ssize_t>(cols));
  if (v.empty())
    return py::array_t<T>(shape);
  auto* held = new std::vector<T>(std::move(v));
  py::capsule owner(held, [](void* q) { delete static_cast<std::vector<T>*>(q); });
  return py::array_t<T>(shape, held->data(), owner);
}

py::tuple voxelSums(const py::array_t<double>& points, double leaf, std::int64_t block, bool cells)
{
  if (points.ndim() != 2 || points.shape(1) != 3)
    throw py::value_error("points must be an (N, 3) array");
  if (!(leaf > 0.0) || block < 1)
    throw py::value_error("voxel filter: a leaf > 0 and a block >= 1 voxels");
  const PointsView p = points.unchecked<2>();
  VoxelSums v;
  {
    py::gil_scoped_release release;
    v = voxelSumsOf(p, leaf, block, cells);
  }
  const std::size_t m = v.counts.size();
  py::object c = py::none();
  if (cells)
    c = toArray(std::move(v.cells), m, 3);
  py::array_t<double> s = toArray(std::move(v.sums), m, 3);
  py::array_t<std::int64_t> k = toArray(std::move(v.counts), m, 0);
  return py::make_tuple(c, s, k);
}

using CArrayI = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>;
using CArrayD = py::array_t<double, py::array::c_style | py::array::forcecast>;

void checkVoxels(const CArrayI& cells, const CArrayD& sums, const CArrayI& counts, const char* which)
{
  if (cells.ndim() != 2 || cells.shape(1) != 3 || sums.ndim() != 2 || sums.shape(1) != 3 ||
      counts.ndim() != 1 || sums.shape(0) != cells.shape(0) || counts.shape(0) != cells.shape(0))
    throw py::value_error(std::string("voxel_merge: ") + which +
                          ": expected cells (M, 3), sums (M, 3) and counts (M,)");
}

// Two sets of voxels, each sorted by key, as one: a voxel in both gets
// (+0.0 + its first sum) + its second sum and the two counts added.
py::tuple voxelMerge(const CArrayI& cells_a, const CArrayD& sums_a, const CArrayI& counts_a,
                     const CArrayI& cells_b, const CArrayD& sums_b, const CArrayI& counts_b, std::int64_t block)
{
  checkVoxels(cells_a, sums_a, counts_a, "the first voxels");
  checkVoxels(cells_b, sums_b, counts_b, "the second voxels");
  if (block < 1)
    throw py::value_error("voxel_merge: a block >= 1 voxels");
  const std::int64_t b = std::min<std::int64_t>(block, static_cast<std::int64_t>(kMaxCell));
  const std::size_t na = static_cast<std::size_t>(cells_a.shape(0));
  const std::size_t nb = static_cast<std::size_t>(cells_b.shape(0));
  const std::int64_t *ca = cells_a.data(), *cb = cells_b.data(), *ka = counts_a.data(), *kb = counts_b.data();
  const double *sa = sums_a.data(), *sb = sums_b.data();
  VoxelSums out;
  {
    py::gil_scoped_release release;
    out.cells.reserve(3 * (na + nb));
    out.sums.reserve(3 * (na + nb));
    out.counts.reserve(na + nb);
    std::size_t i = 0, j = 0;
    while (i < na || j < nb)
    {
      const bool take_a = j == nb || (i < na && !voxelLess(cb + 3 * j, ca + 3 * i, b));
      const bool take_b = i == na || (j < nb && !voxelLess(ca + 3 * i, cb + 3 * j, b));
      const std::int64_t* cell = take_a ? ca + 3 * i : cb + 3 * j;
      out.cells.insert(out.cells.end(), cell, cell + 3);
      std::int64_t count = 0;
      for (int c = 0; c < 3; ++c)
      {
        double s = 0.0;
        if (take_a)
          s += sa[3 * i + c];
        if (take_b)
          s += sb[3 * j + c];
        out.sums.push_back(s);
      }
      if (take_a)
        count += ka[i++];
      if (take_b)
        count += kb[j++];
      out.counts.push_back(count);
    }
  }
  const std::size_t m = out.counts.size();
  return py::make_tuple(toArray(std::move(out.cells), m, 3), toArray(std::move(out.sums), m, 3),
                        toArray(std::move(out.counts), m, 0));
}

}  // namespace

PYBIND11_MODULE(_cloud_io, m)
{
  m.doc() = "LZF for PCD's DATA binary_compressed (subt_scoring.maps.cloud_io) and the voxel "
            "filter of subt_scoring.maps.metrics";
  m.attr("__version__") = SUBT_SCORING_VERSION;
  py::register_exception<LzfError>(m, "LzfError", PyExc_ValueError);
  m.def("lzf_decompress", &lzfDecompress, py::arg("data"), py::arg("size"),
        "The LZF stream `data` decompressed: a numpy uint8 array of exactly `size` bytes, or "
        "LzfError.");
  m.def("lzf_compress", &lzfCompress, py::arg("data"), "`data`'s bytes as an LZF stream (bytes).");
  py::register_exception<VoxelRangeError>(m, "VoxelRangeError", PyExc_ValueError);
  m.def("voxel_sums", &voxelSums, py::arg("points"), py::arg("leaf"), py::arg("block"), py::arg("cells"),
        "(cells (M, 3) int64 or None, sums (M, 3), counts (M,) int64) of the occupied voxels of "
        "`points`, sorted by voxel key.");
  m.def("voxel_merge", &voxelMerge, py::arg("cells_a"), py::arg("sums_a"), py::arg("counts_a"),
        py::arg("cells_b"), py::arg("sums_b"), py::arg("counts_b"), py::arg("block"),
        "Two voxel_sums results (with cells) merged into one, sorted by voxel key.");
}
