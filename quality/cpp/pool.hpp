// Objects shared through reference-counted handles and reused once no handle refers to them
// any more, with the capacity of their vectors: the search's solved nodes (their forces and
// LP basis), which a node's heap entry and all its children's share, and which would
// otherwise be allocated anew for every LP (std::make_shared, and a copy of each vector).
//
// Not thread-safe (one pool serves one search); the pool must outlive its handles, and must
// not move while any exists (hold it by std::unique_ptr).
#pragma once

#include <memory>
#include <utility>
#include <vector>

namespace cagegrasp {

template <class T>
class SharedPool {
  struct Slot {
    T value;
    int refs = 0;
  };

 public:
  class Ref {
   public:
    Ref() = default;
    Ref(const Ref& o) : pool_(o.pool_), slot_(o.slot_) {
      if (slot_) ++slot_->refs;
    }
    Ref(Ref&& o) noexcept : pool_(o.pool_), slot_(o.slot_) { o.slot_ = nullptr; }
    Ref& operator=(Ref o) noexcept {
      std::swap(pool_, o.pool_);
      std::swap(slot_, o.slot_);
      return *this;
    }
    ~Ref() {
      if (slot_ && --slot_->refs == 0) pool_->free_.push_back(slot_);
    }
    explicit operator bool() const { return slot_ != nullptr; }
    const T& operator*() const { return slot_->value; }
    const T* operator->() const { return &slot_->value; }

   private:
    friend class SharedPool;
    Ref(SharedPool* pool, Slot* slot) : pool_(pool), slot_(slot) { ++slot_->refs; }
    SharedPool* pool_ = nullptr;
    Slot* slot_ = nullptr;
  };

  // A handle to an object no other handle refers to, and the object to fill in (it holds
  // whatever it held when last used: the caller overwrites every field).
  Ref make(T*& value) {
    Slot* slot;
    if (free_.empty()) {
      slots_.push_back(std::make_unique<Slot>());
      slot = slots_.back().get();
    } else {
      slot = free_.back();
      free_.pop_back();
    }
    value = &slot->value;
    return Ref(this, slot);
  }

 private:
  std::vector<std::unique_ptr<Slot>> slots_;  // every object, at a fixed address
  std::vector<Slot*> free_;                   // those no handle refers to
};

}  // namespace cagegrasp
