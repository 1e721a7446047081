// The default way World joins a prop to the floor: the props room's search
// (props::connect_prop, native/props/connect.h). Kept apart so the runtime
// itself only sees PropLinks (tests hand-make them).
#include "props/connect.h"
#include "runtime/world.h"

namespace mp {

PropConnector default_prop_connector() {
  return [](const Library& lib, const Layout& layout, const PropInstance& inst) {
    return props::connect_prop(lib, layout, inst);
  };
}

}  // namespace mp
