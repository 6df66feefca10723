// The one-thread sorted collide of shaders/collide.wgsl (linear cell order, the contact mask,
// the fused integrate and next-step hash) written in CUDA, to time and profile (ncu) the same
// algorithm on the same particles as the wgpu engine: a state written by
// examples/state_dump.rs. Variants leave parts out, so their differences place the time
// (BENCHMARKS.md, ninth round). Not part of the product: a measuring tool for the device.
//   nvcc -O3 -arch=sm_90 -o collide_probe bench/cuda/collide_probe.cu
//   ./collide_probe STATE [MODE]   (MODE given: only that variant, for ncu)
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <unordered_map>
#include <vector>

// Mirror of layout::SimUniforms / SimUniforms in shaders/common.wgsl (144 bytes).
struct U {
  float gravity[3]; float dt;
  float world_min[3]; float radius;
  float world_max[3]; float drag;
  float cc[3]; float cr;
  float cv[3]; float wall;
  uint32_t grid[3]; uint32_t n;
  uint32_t bits[3]; uint32_t num_cells;
  float stiffness, damping, shear, attraction, inv_cell;
  uint32_t max_per_cell, cell_order, pad;
};
static_assert(sizeof(U) == 144, "SimUniforms is 144 bytes");

__constant__ U u;

#define CK(x) do { cudaError_t e = (x); if (e != cudaSuccess) { \
  fprintf(stderr, "%s:%d %s\n", __FILE__, __LINE__, cudaGetErrorString(e)); exit(1); } } while (0)

__device__ __forceinline__ float3 sub(float3 a, float3 b) { return make_float3(a.x - b.x, a.y - b.y, a.z - b.z); }
__device__ __forceinline__ float3 add(float3 a, float3 b) { return make_float3(a.x + b.x, a.y + b.y, a.z + b.z); }
__device__ __forceinline__ float3 mul(float3 a, float s) { return make_float3(a.x * s, a.y * s, a.z * s); }
__device__ __forceinline__ float dot3(float3 a, float3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
__device__ __forceinline__ float3 xyz(float4 a) { return make_float3(a.x, a.y, a.z); }

__device__ __forceinline__ float3 spheres(float3 pa, float3 pb, float3 va, float3 vb, float ra, float rb, float att) {
  float3 rel = sub(pb, pa);
  float d2 = dot3(rel, rel), cd = ra + rb;
  if (d2 >= cd * cd || d2 == 0.0f) return make_float3(0, 0, 0);
  float dist = sqrtf(d2);
  float3 n = mul(rel, 1.0f / dist);
  float3 rv = sub(vb, va);
  float3 tv = sub(rv, mul(n, dot3(rv, n)));
  return add(add(add(mul(n, -u.stiffness * (cd - dist)), mul(rv, u.damping)), mul(tv, u.shear)), mul(rel, att));
}

__device__ __forceinline__ int3 cell_of(float3 p) {
  return make_int3((int)floorf((p.x - u.world_min[0]) * u.inv_cell), (int)floorf((p.y - u.world_min[1]) * u.inv_cell),
                   (int)floorf((p.z - u.world_min[2]) * u.inv_cell));
}
// The cell wrapped into the grid, modulo per axis (common.wgsl's wrap_cell; c >= -grid).
__device__ __forceinline__ int3 wrap_of(int3 c) {
  return make_int3((int)((uint32_t)(c.x + (int)u.grid[0]) % u.grid[0]), (int)((uint32_t)(c.y + (int)u.grid[1]) % u.grid[1]),
                   (int)((uint32_t)(c.z + (int)u.grid[2]) % u.grid[2]));
}
// Hash of a wrapped cell's neighbour c (each coordinate at most one cell outside the grid),
// wrapped by selects (common.wgsl's near_cell).
__device__ __forceinline__ uint32_t hash_of(int3 c) {
  int gx = u.grid[0], gy = u.grid[1], gz = u.grid[2];
  uint32_t x = c.x < 0 ? c.x + gx : (c.x >= gx ? c.x - gx : c.x);
  uint32_t y = c.y < 0 ? c.y + gy : (c.y >= gy ? c.y - gy : c.y);
  uint32_t z = c.z < 0 ? c.z + gz : (c.z >= gz ? c.z - gz : c.z);
  return (z * u.grid[1] + y) * u.grid[0] + x;
}

// The collider's acceleration added to f, then the Euler step with the walls: (np, nv).
__device__ __forceinline__ void advance(float3 p, float3 v, float3 f, float3& np, float3& nv) {
  float3 fc = spheres(p, make_float3(u.cc[0], u.cc[1], u.cc[2]), v, make_float3(u.cv[0], u.cv[1], u.cv[2]), u.radius, u.cr, 0.0f);
  nv = add(v, mul(add(f, fc), u.dt));
  nv = mul(add(nv, mul(make_float3(u.gravity[0], u.gravity[1], u.gravity[2]), u.dt)), u.drag);
  np = add(p, mul(nv, u.dt));
  float* pp = &np.x; float* vv = &nv.x;
#pragma unroll
  for (int a = 0; a < 3; a++) {
    float hi = u.world_max[a] - u.radius, lo = u.world_min[a] + u.radius;
    if (pp[a] > hi) { pp[a] = hi; vv[a] *= -u.wall; }
    if (pp[a] < lo) { pp[a] = lo; vv[a] *= -u.wall; }
  }
}

// Modes: 0 as the wgpu default at >= 1M (mask, next hash); 1 the plain candidate loop; 2 mask
// without the next hash; 3 candidates tested and masked, no contact force; 4 the row bounds
// only; 5 the particle's own load, integrate and stores only; 6 as 0 without the block total;
// 7 as 0 without the rank (the block total only).
template <int MODE>
__device__ __forceinline__ void range_force(uint32_t first, uint32_t last, const float4* __restrict__ pos,
                                            const float4* __restrict__ vel, float3 p, float3 v, float3& f) {
  float cd = 2.0f * u.radius;
  if (MODE == 4) { f.x += (float)(last - first); return; }
  if (MODE == 1) {
    for (uint32_t j = first; j < last; j++) {
      float3 q = xyz(pos[j]); float3 rel = sub(q, p);
      if (dot3(rel, rel) < cd * cd) f = add(f, spheres(p, q, v, xyz(vel[j]), u.radius, u.radius, u.attraction));
    }
    return;
  }
  for (uint32_t base = first; base < last; base += 32) {
    uint32_t mask = 0, end = min(last, base + 32);
    for (uint32_t j = base; j < end; j++) {
      float3 rel = sub(xyz(pos[j]), p); float d2 = dot3(rel, rel);
      if (d2 < cd * cd && d2 > 0.0f) mask |= 1u << (j - base);
    }
    if (MODE == 3) { f.x += (float)__popc(mask); continue; }
    while (mask) {
      uint32_t j = base + __ffs(mask) - 1; mask &= mask - 1;
      f = add(f, spheres(p, xyz(pos[j]), v, xyz(vel[j]), u.radius, u.radius, u.attraction));
    }
  }
}

template <int MODE>
__global__ void collide(const float4* __restrict__ pos, const float4* __restrict__ vel, const uint32_t* __restrict__ start,
                        float4* pos_out, float4* vel_out, uint32_t* next_counts, uint32_t* next_hashes, uint32_t* next_ranks,
                        uint32_t* next_blocks) {
  uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= u.n) return;
  float3 p = xyz(pos[i]), v = xyz(vel[i]);
  float3 f = make_float3(0, 0, 0);
  if (MODE != 5) {
    int3 c = wrap_of(cell_of(p));
    for (int r = 0; r < 9; r++) {
      int y = r % 3 - 1, z = r / 3 - 1;
      if (c.x >= 1 && c.x + 1 < (int)u.grid[0]) {
        uint32_t h = hash_of(make_int3(c.x - 1, c.y + y, c.z + z));
        range_force<MODE>(start[h], start[h + 3], pos, vel, p, v, f);
      } else {
        for (int x = -1; x <= 1; x++) {
          uint32_t h = hash_of(make_int3(c.x + x, c.y + y, c.z + z));
          range_force<MODE>(start[h], start[h + 1], pos, vel, p, v, f);
        }
      }
    }
  }
  float3 np, nv;
  advance(p, v, f, np, nv);
  pos_out[i] = make_float4(np.x, np.y, np.z, 0.0f);
  vel_out[i] = make_float4(nv.x, nv.y, nv.z, 0.0f);
  if (MODE == 0 || MODE == 1 || MODE >= 6) {
    uint32_t h = hash_of(wrap_of(cell_of(np)));
    next_hashes[i] = h;
    if (MODE != 7) next_ranks[i] = atomicAdd(&next_counts[h], 1u);
    if (MODE != 6) atomicAdd(&next_blocks[h / 1024], 1u);
  }
}

// Modes 8-11, each as mode 6 (the next step's rank, no block total: the wgpu engine counts
// block totals per workgroup) with the contact mask: 8 positions and velocities interleaved
// (one 32-byte record per particle, so a contact's velocity shares the sector of the position
// the test loaded); 9 the contacts of each z slab's three rows computed after all three rows
// are masked, in one loop (a lane takes its next contact from the first row with one left: the
// same sum in the same order, but a warp runs it as often as its lane with the most contacts in
// the slab, not the sum of each row's most); 10 the same over all nine rows; 11 = 9 + 8.
template <bool AOS>
__device__ __forceinline__ float4 ld_pos(const float4* __restrict__ pos, const float4* __restrict__ body, uint32_t j) {
  return AOS ? body[2 * (size_t)j] : pos[j];
}
template <bool AOS>
__device__ __forceinline__ float4 ld_vel(const float4* __restrict__ vel, const float4* __restrict__ body, uint32_t j) {
  return AOS ? body[2 * (size_t)j + 1] : vel[j];
}

template <bool AOS, int D>
__device__ __forceinline__ void flush(uint32_t (&fst)[D], uint32_t (&msk)[D], const float4* __restrict__ pos,
                                      const float4* __restrict__ vel, const float4* __restrict__ body, float3 p, float3 v, float3& f) {
  while (true) {
    uint32_t j = 0; bool any = false;
#pragma unroll
    for (int k = 0; k < D; k++) {
      if (!any && msk[k]) { j = fst[k] + __ffs(msk[k]) - 1; msk[k] &= msk[k] - 1; any = true; }
    }
    if (!any) break;
    f = add(f, spheres(p, xyz(ld_pos<AOS>(pos, body, j)), v, xyz(ld_vel<AOS>(vel, body, j)), u.radius, u.radius, u.attraction));
  }
}

template <bool AOS, int D>
__global__ void collide_d(const float4* __restrict__ pos, const float4* __restrict__ vel, const float4* __restrict__ body,
                          const uint32_t* __restrict__ start, float4* pos_out, float4* vel_out, uint32_t* next_counts,
                          uint32_t* next_ranks, float4* body_out) {
  uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= u.n) return;
  float3 p = xyz(ld_pos<AOS>(pos, body, i)), v = xyz(ld_vel<AOS>(vel, body, i));
  float3 f = make_float3(0, 0, 0);
  float cd = 2.0f * u.radius;
  int3 c = wrap_of(cell_of(p));
  bool inner = c.x >= 1 && c.x + 1 < (int)u.grid[0];
  for (int g = 0; g < 9; g += D) {
    uint32_t fst[D], msk[D];
#pragma unroll
    for (int k = 0; k < D; k++) { fst[k] = 0; msk[k] = 0; }
#pragma unroll
    for (int k = 0; k < D; k++) {
      int r = g + k, y = r % 3 - 1, z = r / 3 - 1;
      uint32_t a, b;
      if (inner) {
        uint32_t h = hash_of(make_int3(c.x - 1, c.y + y, c.z + z));
        a = start[h]; b = start[h + 3];
      } else {
        a = b = 0;
      }
      if (inner && b - a <= 32) {
        fst[k] = a;
        uint32_t m = 0;
        for (uint32_t j = a; j < b; j++) {
          float3 rel = sub(xyz(ld_pos<AOS>(pos, body, j)), p); float d2 = dot3(rel, rel);
          if (d2 < cd * cd && d2 > 0.0f) m |= 1u << (j - a);
        }
        msk[k] = m;
      } else {
        // A long row or the box's x edge: the deferred rows first, then this row at once.
        flush<AOS, D>(fst, msk, pos, vel, body, p, v, f);
        for (int x = inner ? -1 : -1; x <= (inner ? -1 : 1); x++) {
          uint32_t lo, hi;
          if (inner) { lo = a; hi = b; } else {
            uint32_t h = hash_of(make_int3(c.x + x, c.y + y, c.z + z)); lo = start[h]; hi = start[h + 1];
          }
          for (uint32_t j = lo; j < hi; j++) {
            float3 q = xyz(ld_pos<AOS>(pos, body, j)); float3 rel = sub(q, p);
            if (dot3(rel, rel) < cd * cd) f = add(f, spheres(p, q, v, xyz(ld_vel<AOS>(vel, body, j)), u.radius, u.radius, u.attraction));
          }
        }
      }
    }
    flush<AOS, D>(fst, msk, pos, vel, body, p, v, f);
  }
  float3 np, nv;
  advance(p, v, f, np, nv);
  if (AOS) {
    body_out[2 * (size_t)i] = make_float4(np.x, np.y, np.z, 0.0f);
    body_out[2 * (size_t)i + 1] = make_float4(nv.x, nv.y, nv.z, 0.0f);
  } else {
    pos_out[i] = make_float4(np.x, np.y, np.z, 0.0f);
    vel_out[i] = make_float4(nv.x, nv.y, nv.z, 0.0f);
  }
  uint32_t h = hash_of(wrap_of(cell_of(np)));
  next_ranks[i] = atomicAdd(&next_counts[h], 1u);
}

typedef void (*Kernel)(const float4*, const float4*, const uint32_t*, float4*, float4*, uint32_t*, uint32_t*, uint32_t*, uint32_t*);
static const Kernel kernels[8] = {collide<0>, collide<1>, collide<2>, collide<3>, collide<4>, collide<5>, collide<6>, collide<7>};
static const char* names[8] = {"mask + next hash (wgpu default)", "plain loop + next hash", "mask, no next hash",
                               "candidates masked, no contact force", "row bounds only", "own particle only",
                               "mask + next hash without the block total", "mask + next hash without the rank"};

int main(int argc, char** argv) {
  if (argc < 2) { fprintf(stderr, "usage: collide_probe STATE [MODE]\n"); return 2; }
  FILE* fp = fopen(argv[1], "rb");
  if (!fp) { perror(argv[1]); return 1; }
  char magic[8]; uint32_t n = 0, ub = 0; U h;
  if (fread(magic, 1, 8, fp) != 8 || memcmp(magic, "PSIMDMP1", 8) || fread(&n, 4, 1, fp) != 1 || fread(&ub, 4, 1, fp) != 1 ||
      ub != sizeof(U) || fread(&h, sizeof(U), 1, fp) != 1 || h.cell_order != 0 || h.n != n) {
    fprintf(stderr, "%s: not a linear-order state dump\n", argv[1]); return 1;
  }
  std::vector<float> p4(4 * (size_t)n), v4(4 * (size_t)n);
  if (fread(p4.data(), 16, n, fp) != n || fread(v4.data(), 16, n, fp) != n) { fprintf(stderr, "short file\n"); return 1; }
  fclose(fp);
  // The grid of the next step, as reorder builds it: a counting sort by cell (stable).
  auto cell = [&](const float* q, int a) { return (int)floorf((q[a] - h.world_min[a]) * h.inv_cell); };
  auto wrap = [](int c, uint32_t g) { return (uint32_t)(((c % (int)g) + (int)g) % (int)g); };
  auto hash = [&](int x, int y, int z) { return (wrap(z, h.grid[2]) * h.grid[1] + wrap(y, h.grid[1])) * h.grid[0] + wrap(x, h.grid[0]); };
  std::vector<uint32_t> hs(n), start(h.num_cells + 1, 0);
  for (uint32_t i = 0; i < n; i++) { const float* q = &p4[4 * (size_t)i]; hs[i] = hash(cell(q, 0), cell(q, 1), cell(q, 2)); start[hs[i] + 1]++; }
  for (uint32_t c = 0; c < h.num_cells; c++) start[c + 1] += start[c];
  std::vector<uint32_t> fill(start.begin(), start.end() - 1);
  std::vector<float> sp(p4.size()), sv(v4.size());
  for (uint32_t i = 0; i < n; i++) {
    uint32_t d = fill[hs[i]]++;
    memcpy(&sp[4 * (size_t)d], &p4[4 * (size_t)i], 16); memcpy(&sv[4 * (size_t)d], &v4[4 * (size_t)i], 16);
  }
  // The work: candidates (particles in the 9 row ranges) and contacts per particle, and how
  // much of it a warp of 32 consecutive particles runs in lockstep (per row, the longest range
  // and the most contacts among its lanes, against their mean).
  double cand = 0, cont = 0, cand_max = 0, cont_max = 0, slab_max = 0, hood_max = 0;
  float cd2 = 4.0f * h.radius * h.radius;
  for (uint32_t w = 0; w < n; w += 32) {
    std::vector<uint32_t> slab(32 * 3, 0);
    for (int r = 0; r < 9; r++) {
      uint32_t lmax = 0, kmax = 0;
      for (uint32_t i = w; i < std::min(n, w + 32); i++) {
        const float* q = &sp[4 * (size_t)i];
        int cx = cell(q, 0), cy = cell(q, 1) + r % 3 - 1, cz = cell(q, 2) + r / 3 - 1;
        uint32_t len = 0, k = 0;
        for (int x = -1; x <= 1; x++) {
          uint32_t c = hash(cx + x, cy, cz);
          for (uint32_t j = start[c]; j < start[c + 1]; j++) {
            const float* o = &sp[4 * (size_t)j];
            float dx = o[0] - q[0], dy = o[1] - q[1], dz = o[2] - q[2], d2 = dx * dx + dy * dy + dz * dz;
            k += d2 < cd2 && d2 > 0.0f;
          }
          len += start[c + 1] - start[c];
        }
        cand += len; cont += k; lmax = std::max(lmax, len); kmax = std::max(kmax, k);
        slab[3 * (i - w) + r / 3] += k;
      }
      cand_max += 32.0 * lmax; cont_max += 32.0 * kmax;
    }
    uint32_t hmax = 0, smax[3] = {0, 0, 0};
    for (uint32_t l = 0; l < 32; l++) {
      hmax = std::max(hmax, slab[3 * l] + slab[3 * l + 1] + slab[3 * l + 2]);
      for (int z = 0; z < 3; z++) smax[z] = std::max(smax[z], slab[3 * l + z]);
    }
    slab_max += 32.0 * (smax[0] + smax[1] + smax[2]); hood_max += 32.0 * hmax;
  }
  printf("n %u grid %u x %u x %u: %.2f candidates, %.2f contacts per particle; lockstep per warp row: %.2f candidate and %.2f contact trips per particle; contacts deferred per slab %.2f, per neighbourhood %.2f trips\n",
         n, h.grid[0], h.grid[1], h.grid[2], cand / n, cont / n, cand_max / n, cont_max / n, slab_max / n, hood_max / n);
  // Candidates per particle on other grids for the same state (cells wrapped modulo the size,
  // any size): what more cells, or a fold that is not a power of two, would save.
  {
    int box[3];
    for (int a = 0; a < 3; a++) box[a] = (int)ceilf((h.world_max[a] - h.world_min[a]) * h.inv_cell);
    auto cands = [&](int gx, int gy, int gz) {
      auto wrap = [](int c, int g) { return (uint64_t)(((c % g) + g) % g); };
      auto key = [&](int x, int y, int z) { return (wrap(z, gz) * gy + wrap(y, gy)) * gx + wrap(x, gx); };
      std::unordered_map<uint64_t, uint32_t> m; m.reserve(2 * (size_t)n);
      for (uint32_t i = 0; i < n; i++) { const float* q = &sp[4 * (size_t)i]; m[key(cell(q, 0), cell(q, 1), cell(q, 2))]++; }
      double t = 0;
      for (uint32_t i = 0; i < n; i++) {
        const float* q = &sp[4 * (size_t)i];
        int cx = cell(q, 0), cy = cell(q, 1), cz = cell(q, 2);
        for (int dz = -1; dz <= 1; dz++) for (int dy = -1; dy <= 1; dy++) for (int dx = -1; dx <= 1; dx++) {
          auto it = m.find(key(cx + dx, cy + dy, cz + dz)); if (it != m.end()) t += it->second;
        }
      }
      printf("  grid %d x %d x %d (%.1f cells per particle): %.2f candidates per particle\n", gx, gy, gz, (double)gx * gy * gz / n, t / n);
    };
    int gx = h.grid[0], gy = h.grid[1], gz = h.grid[2];
    cands(gx, gy, gz);
    cands(box[0], box[1], box[2]);
    // Each axis of the current grid grown by 1.5x and 2x in turn (up to the box; not at 16M,
    // where each count takes half a minute).
    for (int a = 0; a < 3 && n <= (1u << 22); a++) for (int f2 : {3, 4}) {
      int g[3] = {gx, gy, gz};
      g[a] = std::min(box[a], g[a] * f2 / 2);
      if (g[a] != (int)h.grid[a]) cands(g[0], g[1], g[2]);
    }
  }

  CK(cudaMemcpyToSymbol(u, &h, sizeof(U)));
  float4 *pos, *vel, *pos_out, *vel_out; uint32_t *st, *counts, *hashes, *ranks, *blocks;
  size_t nb = 16 * (size_t)n;
  CK(cudaMalloc(&pos, nb)); CK(cudaMalloc(&vel, nb)); CK(cudaMalloc(&pos_out, nb)); CK(cudaMalloc(&vel_out, nb));
  CK(cudaMalloc(&st, 4 * start.size())); CK(cudaMalloc(&counts, 4 * (size_t)h.num_cells));
  CK(cudaMalloc(&hashes, 4 * (size_t)n)); CK(cudaMalloc(&ranks, 4 * (size_t)n));
  size_t nblocks = h.num_cells / 1024 + 1;
  CK(cudaMalloc(&blocks, 4 * nblocks));
  CK(cudaMemcpy(pos, sp.data(), nb, cudaMemcpyHostToDevice)); CK(cudaMemcpy(vel, sv.data(), nb, cudaMemcpyHostToDevice));
  CK(cudaMemcpy(st, start.data(), 4 * start.size(), cudaMemcpyHostToDevice));
  // The interleaved copy for modes 8 and 11: position then velocity per particle.
  float4 *body, *body_out;
  {
    std::vector<float> b(8 * (size_t)n);
    for (size_t k = 0; k < n; k++) { memcpy(&b[8 * k], &sp[4 * k], 16); memcpy(&b[8 * k + 4], &sv[4 * k], 16); }
    CK(cudaMalloc(&body, 2 * nb)); CK(cudaMalloc(&body_out, 2 * nb));
    CK(cudaMemcpy(body, b.data(), 2 * nb, cudaMemcpyHostToDevice));
  }
  int only = argc > 2 ? atoi(argv[2]) : -1;
  cudaEvent_t e0, e1; CK(cudaEventCreate(&e0)); CK(cudaEventCreate(&e1));
  typedef void (*KernelD)(const float4*, const float4*, const float4*, const uint32_t*, float4*, float4*, uint32_t*, uint32_t*, float4*);
  static const KernelD dkernels[4] = {collide_d<true, 1>, collide_d<false, 3>, collide_d<false, 9>, collide_d<true, 3>};
  static const char* dnames[4] = {"as 6, pos and vel interleaved", "as 6, contacts per z slab", "as 6, contacts per neighbourhood",
                                  "as 6, contacts per z slab, interleaved"};
  auto launch = [&](int m, int wg) {
    if (m < 8) kernels[m]<<<(n + wg - 1) / wg, wg>>>(pos, vel, st, pos_out, vel_out, counts, hashes, ranks, blocks);
    else dkernels[m - 8]<<<(n + wg - 1) / wg, wg>>>(pos, vel, body, st, pos_out, vel_out, counts, ranks, body_out);
  };
  for (int m = 0; m < 12; m++) {
    if (only >= 0 && m != only) continue;
    for (int wg : {64, 256}) {
      if (only >= 0 && wg != 64) continue;
      if (m >= 8 && wg != 64) continue;
      std::vector<float> t;
      for (int it = 0; it < (only >= 0 ? 3 : 23); it++) {
        CK(cudaMemsetAsync(counts, 0, 4 * (size_t)h.num_cells)); CK(cudaMemsetAsync(blocks, 0, 4 * nblocks));
        CK(cudaEventRecord(e0));
        launch(m, wg);
        CK(cudaEventRecord(e1)); CK(cudaEventSynchronize(e1)); CK(cudaGetLastError());
        float ms; CK(cudaEventElapsedTime(&ms, e0, e1));
        if (it >= 3) t.push_back(ms * 1000.0f);
      }
      if (t.empty()) continue;
      std::sort(t.begin(), t.end());
      printf("  mode %d, %3d threads: median %8.1f us, min %8.1f us  (%s)\n", m, wg, t[t.size() / 2], t[0], m < 8 ? names[m] : dnames[m - 8]);
    }
  }
  // Modes 8-11 against mode 6: the same velocities bit for bit (the same sums in the same order).
  if (only < 0) {
    std::vector<float> ref(4 * (size_t)n), got(8 * (size_t)n);
    CK(cudaMemsetAsync(counts, 0, 4 * (size_t)h.num_cells)); CK(cudaMemsetAsync(blocks, 0, 4 * nblocks));
    launch(6, 64);
    CK(cudaMemcpy(ref.data(), vel_out, nb, cudaMemcpyDeviceToHost));
    for (int m = 8; m < 12; m++) {
      CK(cudaMemsetAsync(counts, 0, 4 * (size_t)h.num_cells));
      launch(m, 64);
      bool aos = m == 8 || m == 11;
      size_t diff = 0;
      if (aos) {
        CK(cudaMemcpy(got.data(), body_out, 2 * nb, cudaMemcpyDeviceToHost));
        for (size_t k = 0; k < n; k++) for (int c = 0; c < 4; c++) diff += got[8 * k + 4 + c] != ref[4 * k + c];
      } else {
        CK(cudaMemcpy(got.data(), vel_out, nb, cudaMemcpyDeviceToHost));
        for (size_t k = 0; k < ref.size(); k++) diff += got[k] != ref[k];
      }
      printf("  mode %d vs mode 6 velocities: %zu of %zu floats differ\n", m, diff, ref.size());
    }
  }
  // Check mode 0 against the plain loop: the same sums in the same order.
  if (only < 0) {
    std::vector<float> a(4 * (size_t)n), b(4 * (size_t)n);
    CK(cudaMemsetAsync(counts, 0, 4 * (size_t)h.num_cells));
    collide<0><<<(n + 63) / 64, 64>>>(pos, vel, st, pos_out, vel_out, counts, hashes, ranks, blocks);
    CK(cudaMemcpy(a.data(), vel_out, nb, cudaMemcpyDeviceToHost));
    CK(cudaMemsetAsync(counts, 0, 4 * (size_t)h.num_cells));
    collide<1><<<(n + 63) / 64, 64>>>(pos, vel, st, pos_out, vel_out, counts, hashes, ranks, blocks);
    CK(cudaMemcpy(b.data(), vel_out, nb, cudaMemcpyDeviceToHost));
    size_t diff = 0;
    for (size_t k = 0; k < a.size(); k++) diff += a[k] != b[k];
    printf("  mode 0 vs mode 1 velocities: %zu of %zu floats differ\n", diff, a.size());
  }
  return 0;
}
