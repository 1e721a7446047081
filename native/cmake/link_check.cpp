// Translation unit of the link checks (native/CMakeLists.txt): the shared
// objects mp_base_link_check and mp_runtime_link_check hold nothing of their
// own; their link, with every object of the libraries and no undefined
// symbol allowed, is the check.
namespace mp::link_check {
int anchor() { return 0; }
}  // namespace mp::link_check
