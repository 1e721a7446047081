#pragma once
// Rows of values stored once each (hash-consed): a per-cell table whose
// rows repeat (every interior cell of a uniform grid has the same safety
// values) keeps one row id per cell and each distinct row once.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace mp {

template <class T>
class RowPool {
 public:
  // The id of the row v[0, n), adding it when no equal row is stored.
  std::int32_t intern(const T* v, std::size_t n) {
    const std::size_t h = std::hash<std::string_view>{}(
        std::string_view(reinterpret_cast<const char*>(v), n * sizeof(T)));
    auto [lo, hi] = index_.equal_range(h);
    for (auto it = lo; it != hi; ++it)
      if (equal(it->second, v, n)) return it->second;
    const auto id = static_cast<std::int32_t>(offset_.size() - 1);
    data_.insert(data_.end(), v, v + n);
    offset_.push_back(static_cast<std::int64_t>(data_.size()));
    index_.emplace(h, id);
    return id;
  }
  std::int32_t intern(const std::vector<T>& v) { return intern(v.data(), v.size()); }
  const T* row(std::int32_t id) const { return data_.data() + offset_[static_cast<std::size_t>(id)]; }
  std::size_t row_size(std::int32_t id) const {
    return static_cast<std::size_t>(offset_[static_cast<std::size_t>(id) + 1] - offset_[static_cast<std::size_t>(id)]);
  }
  std::int32_t row_count() const { return static_cast<std::int32_t>(offset_.size() - 1); }
  // Bytes the rows take (values and offsets; the lookup index is dropped by seal()).
  std::int64_t bytes() const {
    return static_cast<std::int64_t>(data_.size() * sizeof(T) + offset_.size() * sizeof(std::int64_t));
  }
  // Done adding: free the lookup index.
  void seal() {
    index_ = {};
    data_.shrink_to_fit();
    offset_.shrink_to_fit();
  }
  void clear() { *this = RowPool(); }

 private:
  bool equal(std::int32_t id, const T* v, std::size_t n) const {
    if (row_size(id) != n) return false;
    const T* r = row(id);
    for (std::size_t i = 0; i < n; ++i)
      if (!(r[i] == v[i])) return false;
    return true;
  }

  std::vector<T> data_;
  std::vector<std::int64_t> offset_{0};
  std::unordered_multimap<std::size_t, std::int32_t> index_;
};

}  // namespace mp
