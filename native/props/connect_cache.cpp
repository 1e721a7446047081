#include "props/connect_cache.h"

#include <algorithm>

#include "props/fingerprint.h"

namespace mp::props {

namespace {

// A 64-bit mix over a stride of the samples and connections (and the sizes).
std::uint64_t tile_fingerprint(const Patch& t) {
  Fingerprint fp;
  auto bits = &Fingerprint::bits;
  const size_t S = t.samples.size(), K = t.connections.size();
  fp.mix(S);
  fp.mix(K);
  fp.mix(bits(static_cast<float>(t.size_x)));
  auto sample = [&](size_t i) {
    const RootSample& r = t.samples[i];
    fp.mix(static_cast<std::uint64_t>(static_cast<std::uint32_t>(r.frame)) << 32 | bits(r.x));
    fp.mix(bits(r.y) << 32 | bits(r.yaw));
  };
  for (size_t i = 0; i < S; i += 61) sample(i);
  if (S) sample(S - 1);
  for (size_t k = 0; k < K; k += 7)
    fp.mix(static_cast<std::uint64_t>(static_cast<std::uint32_t>(t.connections[k].first_sample)) << 32 |
           static_cast<std::uint32_t>(t.connections[k].sample_count));
  return fp.value();
}

// The skeleton in full, a stride of the rotations and root offsets.
std::uint64_t motion_fingerprint(const LibraryMotion& m) {
  Fingerprint fp;
  auto bits = &Fingerprint::bits;
  fp.mix(static_cast<std::uint64_t>(m.skeleton.size()));
  for (const Joint& j : m.skeleton.joints) {
    fp.mix(static_cast<std::uint64_t>(static_cast<std::uint32_t>(j.parent)));
    for (int k = 0; k < 3; ++k) fp.mix(bits(static_cast<float>(j.offset[k])));
  }
  for (size_t i = 0; i < m.rotations.size(); i += 97) fp.mix(bits(m.rotations[i]));
  for (size_t i = 0; i < m.root_offsets.size(); i += 31) fp.mix(bits(m.root_offsets[i]));
  return fp.value();
}

}  // namespace

bool ConnectCache::TileKey::operator==(const TileKey& o) const {
  return patch == o.patch && samples == o.samples && connections == o.connections && sample_count == o.sample_count &&
         connection_count == o.connection_count && hash == o.hash;
}

bool ConnectCache::MotionKey::operator==(const MotionKey& o) const {
  return rotations == o.rotations && roots == o.roots && rotation_count == o.rotation_count &&
         root_count == o.root_count && hash == o.hash;
}

ConnectCache::TileKey ConnectCache::key_of(const Patch& t) {
  return {&t, t.samples.data(), t.connections.data(), t.samples.size(), t.connections.size(), tile_fingerprint(t)};
}

ConnectCache::MotionKey ConnectCache::key_of(const LibraryMotion& m) {
  return {m.rotations.data(), m.root_offsets.data(), m.rotations.size(), m.root_offsets.size(),
          motion_fingerprint(m)};
}

std::shared_ptr<const TileIndex> ConnectCache::tile_index(const Patch& tile) {
  const TileKey key = key_of(tile);
  for (size_t i = 0; i < tiles_.size(); ++i)
    if (tiles_[i].first == key) {
      // Most recent first.
      std::rotate(tiles_.begin(), tiles_.begin() + static_cast<long>(i), tiles_.begin() + static_cast<long>(i) + 1);
      return tiles_.front().second;
    }
  auto built = std::make_shared<const TileIndex>(tile);
  tiles_.insert(tiles_.begin(), {key, built});
  if (tiles_.size() > kTileEntries) tiles_.resize(kTileEntries);
  return built;
}

std::shared_ptr<const FramePositions> ConnectCache::frame_positions(const LibraryMotion& motion) {
  const MotionKey key = key_of(motion);
  if (!motion_ || !(motion_key_ == key)) {
    motion_ = std::make_shared<const FramePositions>(compute_frame_positions(motion));
    motion_key_ = key;
    heights_.clear();  // made for the table replaced
  }
  return motion_;
}

std::shared_ptr<const JointsAtHeights> ConnectCache::joints_at_heights(const JointClearance& body) {
  const FramePositions* table = &body.table();
  for (size_t i = 0; i < heights_.size(); ++i) {
    const JointsAtHeights& h = *heights_[i];
    if (h.table == table && h.low_z == body.low_z() && h.high_z == body.high_z()) {
      std::rotate(heights_.begin(), heights_.begin() + static_cast<long>(i), heights_.begin() + static_cast<long>(i) + 1);
      return heights_.front();
    }
  }
  auto built = std::make_shared<const JointsAtHeights>(mp::props::joints_at_heights(body));
  // Kept only for the cached table (a body on another table, e.g. a test's, is
  // answered but not remembered: its address could be reused).
  if (table != motion_.get()) return built;
  heights_.insert(heights_.begin(), built);
  if (heights_.size() > kHeightEntries) heights_.resize(kHeightEntries);
  return built;
}

std::shared_ptr<ReachClasses> ConnectCache::reach_classes(const std::shared_ptr<const TileIndex>& ix,
                                                           const std::shared_ptr<const JointsAtHeights>& heights) {
  reach_.erase(std::remove_if(reach_.begin(), reach_.end(),
                               [](const ReachEntry& e) { return e.ix.expired() || e.heights.expired(); }),
                reach_.end());
  for (size_t i = 0; i < reach_.size(); ++i)
    if (reach_[i].ix.lock() == ix && reach_[i].heights.lock() == heights) {
      std::rotate(reach_.begin(), reach_.begin() + static_cast<long>(i), reach_.begin() + static_cast<long>(i) + 1);
      return reach_.front().classes;
    }
  auto built = std::make_shared<ReachClasses>(*ix, *heights);
  reach_.insert(reach_.begin(), {ix, heights, built});
  if (reach_.size() > kReachEntries) reach_.resize(kReachEntries);
  return built;
}

void ConnectCache::clear() {
  tiles_.clear();
  motion_.reset();
  motion_key_ = MotionKey{};
  heights_.clear();
  reach_.clear();
}

size_t ConnectCache::bytes() const {
  size_t n = 0;
  for (const auto& t : tiles_) n += t.second->bytes();
  if (motion_) n += motion_->bytes();
  for (const auto& h : heights_) n += h->bytes();
  for (const auto& o : reach_) n += o.classes->bytes();
  return n;
}

}  // namespace mp::props
