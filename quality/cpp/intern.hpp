// Interning of fixed-length keys, for the caches of the search (search.hpp): each distinct
// key gets a dense id (0, 1, 2, ... in the order first seen) and the caches are vectors
// indexed by id, instead of maps keyed by strings built for every lookup.  All keys live in
// one buffer, so a lookup allocates nothing and an insertion only when a buffer grows.
//
// A lookup hashes the key (FNV-1a over its bytes) and, for each candidate of the same hash,
// compares the full contents: a collision of hashes costs a comparison and can never take
// one key for another (the answers never depend on the hash).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <vector>

namespace cagegrasp {

template <class T>
class InternTable {
  static_assert(std::is_trivially_copyable<T>::value, "keys are compared as bytes");

 public:
  explicit InternTable(int width = 0) : width_(width) {}

  int width() const { return width_; }
  int size() const { return static_cast<int>(hashes_.size()); }
  // the key of an id: width() elements, valid until the next intern()
  const T* key(int id) const { return data_.data() + static_cast<std::size_t>(id) * width_; }

  // the id of a key of width() elements; -1 when it was never interned
  int find(const T* key) const {
    if (slots_.empty()) return -1;
    return slots_[slot_of(key, hash(key))];
  }

  // the id of a key of width() elements, given the next id when new (*added then true)
  int intern(const T* key, bool* added = nullptr) {
    if (2 * (hashes_.size() + 1) > slots_.size()) grow();
    const std::uint64_t h = hash(key);
    const std::size_t s = slot_of(key, h);
    if (added) *added = slots_[s] < 0;
    if (slots_[s] >= 0) return slots_[s];
    const int id = size();
    data_.insert(data_.end(), key, key + width_);
    hashes_.push_back(h);
    slots_[s] = id;
    return id;
  }

 private:
  std::uint64_t hash(const T* key) const {
    const auto* bytes = reinterpret_cast<const unsigned char*>(key);
    std::uint64_t h = 14695981039346656037ull;
    for (std::size_t i = 0; i < static_cast<std::size_t>(width_) * sizeof(T); ++i) {
      h ^= bytes[i];
      h *= 1099511628211ull;
    }
    return h;
  }

  // the slot holding key (linear probing), or the empty slot where it would go
  std::size_t slot_of(const T* key, std::uint64_t h) const {
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t s = (h ^ (h >> 32)) & mask;; s = (s + 1) & mask) {
      const int id = slots_[s];
      if (id < 0) return s;
      if (hashes_[id] == h &&
          std::memcmp(this->key(id), key, static_cast<std::size_t>(width_) * sizeof(T)) == 0)
        return s;
    }
  }

  // twice the slots (at least 16), every id placed again; the load stays at most one half
  void grow() {
    std::vector<int> slots(slots_.empty() ? 16 : 2 * slots_.size(), -1);
    const std::size_t mask = slots.size() - 1;
    for (int id = 0; id < size(); ++id) {
      std::size_t s = (hashes_[id] ^ (hashes_[id] >> 32)) & mask;
      while (slots[s] >= 0) s = (s + 1) & mask;
      slots[s] = id;
    }
    slots_.swap(slots);
  }

  int width_;
  std::vector<T> data_;                // size() x width_
  std::vector<std::uint64_t> hashes_;  // per id
  std::vector<int> slots_;             // ids by hash, a power of two of them; -1: empty
};

}  // namespace cagegrasp
