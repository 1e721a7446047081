// The default way World joins a prop to the floor: the props room's search
// (props::connect_prop, native/props/connect.h). Kept apart so the runtime
// itself only sees PropLinks (tests hand-make them).
#include <memory>
#include <mutex>

#include "props/connect.h"
#include "props/connect_cache.h"
#include "runtime/world.h"

namespace mp {

PropConnector default_prop_connector() {
  // Each connector owns its cache (a World keeps one connector, so moving a
  // prop re-uses the tile index); the lock covers copies of the connector.
  struct Shared {
    std::mutex lock;
    props::ConnectCache cache;
  };
  auto shared = std::make_shared<Shared>();
  return [shared](const Library& lib, const Layout& layout, const PropInstance& inst) {
    std::lock_guard<std::mutex> hold(shared->lock);
    return props::connect_prop(lib, layout, inst, {}, shared->cache);
  };
}

}  // namespace mp
