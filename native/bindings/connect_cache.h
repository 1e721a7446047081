#pragma once
// The connect step's caller-owned cache (props/connect_cache.h) as Python
// sees it: `_core.props.ConnectCache`, passed as `cache=` to connect_prop and
// `connect_cache=` to the crowd and the layout walk, so a script that
// connects props repeatedly on one library builds each tile index once. A
// lock makes one object safe to share between crowds stepping in other
// threads (the GIL is released around the work).
#include <pybind11/pybind11.h>

#include <memory>
#include <mutex>
#include <string>

#include "common/error.h"
#include "props/connect.h"
#include "props/connect_cache.h"
#include "runtime/world.h"

namespace mp::bindings {

struct SharedConnectCache {
  std::mutex lock;
  props::ConnectCache cache;
};

// `obj` (None, or a props.ConnectCache) as the shared cache; anything else
// is an mp::Error naming `what`.
inline std::shared_ptr<SharedConnectCache> connect_cache_from(const pybind11::handle& obj, const std::string& what) {
  if (obj.is_none()) return nullptr;
  if (!pybind11::isinstance<SharedConnectCache>(obj))
    throw Error(what + " must be a motionpatch._core.props.ConnectCache (or None), not " +
                std::string(pybind11::str(pybind11::type::handle_of(obj).attr("__name__"))));
  return obj.cast<std::shared_ptr<SharedConnectCache>>();
}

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
