#pragma once
// The connect step's caller-owned cache (props/connect_cache.h) as Python
// sees it: `_core.props.ConnectCache`, passed as `cache=` to connect_prop and
// `connect_cache=` to the crowd and the layout walk, so a script that
// connects props repeatedly on one library builds each tile index once. A
// lock makes one object safe to share between crowds stepping in other
// threads (the GIL is released around the work).
#include <memory>
#include <mutex>

#include "props/connect.h"
#include "props/connect_cache.h"
#include "runtime/world.h"

namespace mp::bindings {

struct SharedConnectCache {
  std::mutex lock;
  props::ConnectCache cache;
};

// A connector with `params` over `shared` (a fresh cache of its own when null).
inline PropConnector make_prop_connector(const props::ConnectParams& params,
                                         std::shared_ptr<SharedConnectCache> shared) {
  if (!shared) shared = std::make_shared<SharedConnectCache>();
  return [params, shared](const Library& lib, const Layout& layout, const PropInstance& inst) {
    std::lock_guard<std::mutex> hold(shared->lock);
    return props::connect_prop(lib, layout, inst, params, shared->cache);
  };
}

}  // namespace mp::bindings
