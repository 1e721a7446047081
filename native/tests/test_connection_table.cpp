// The connection table (tiles/connection_table.h) against the copies
// add_symmetric_connections makes: same numbering, entries, exits, costs and
// played frames, and every turned copy the same bytes, so pruning, the build
// report and assembly see the connections they saw when the copies were made.
#include <cmath>
#include <cstring>
#include <vector>

#include "check.h"
#include "tiles/connection_table.h"

using namespace mp;

namespace {

// Base connections of entries [0, base_count) with one, two (in place) and
// three (on the heap) runs, exits on every side, costs with ties.
std::vector<FoundConnection> base_connections(int base_count) {
  std::vector<FoundConnection> out;
  for (int k = 0; k < 9; ++k) {
    FoundConnection f;
    f.entry = k % base_count;
    f.exit = (k * 5) % (4 * base_count);
    std::vector<PlacedRun> runs;
    for (int r = 0; r <= k % 3; ++r) runs.push_back({10 * k + r, 3 + r, 0.3 * k - 1.1 * r, 0.17 * k + r, 1.3 - 0.1 * k});
    f.runs = runs;
    f.end_frame = 10 * k + 7;
    f.length = 0.5 + 0.1 * k;
    f.dx = 0.01 * k - 0.03;
    f.dy = 0.02 - 0.005 * k;
    f.dyaw = 0.05 * (k % 4) - 0.07;
    f.cost = 0.25 * (k % 4);
    out.push_back(f);
  }
  return out;
}

bool same_bytes(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_connection(const FoundConnection& a, const FoundConnection& b) {
  if (a.entry != b.entry || a.exit != b.exit || a.end_frame != b.end_frame || a.runs.size() != b.runs.size())
    return false;
  for (size_t i = 0; i < a.runs.size(); ++i) {
    const PlacedRun &x = a.runs[i], &y = b.runs[i];
    if (x.first != y.first || x.count != y.count || !same_bytes(x.theta, y.theta) || !same_bytes(x.tx, y.tx) ||
        !same_bytes(x.ty, y.ty))
      return false;
  }
  return same_bytes(a.length, b.length) && same_bytes(a.dx, b.dx) && same_bytes(a.dy, b.dy) &&
         same_bytes(a.dyaw, b.dyaw) && same_bytes(a.cost, b.cost);
}

}  // namespace

TEST(table_matches_the_made_copies) {
  const int base_count = 4;
  const double size = 1.6;
  std::vector<FoundConnection> made = base_connections(base_count);
  const ConnectionTable table(made, 4, base_count, size);
  add_symmetric_connections(made, base_count, size, 2);
  CHECK(table.size() == made.size());
  CHECK(table.base_size() * 4 == made.size());
  for (size_t c = 0; c < made.size(); ++c) {
    CHECK(table.entry(c) == made[c].entry);
    CHECK(table.exit(c) == made[c].exit);
    CHECK(table.entries()[c] == made[c].entry && table.exits()[c] == made[c].exit);
    CHECK(same_bytes(table.cost(c), made[c].cost));
    CHECK(table.runs(c).size() == made[c].runs.size());
    for (size_t i = 0; i < made[c].runs.size(); ++i)
      CHECK(table.runs(c)[i].first == made[c].runs[i].first && table.runs(c)[i].count == made[c].runs[i].count);
    CHECK(same_connection(table.connection(c), made[c]));
  }
}

TEST(table_without_copies_is_the_base) {
  const std::vector<FoundConnection> base = base_connections(9);
  const ConnectionTable table(base, 1, 9, 1.6);
  CHECK(table.size() == base.size());
  for (size_t c = 0; c < base.size(); ++c) CHECK(same_connection(table.connection(c), base[c]));
}

TEST(table_refuses_copies_of_copies) {
  std::vector<FoundConnection> base = base_connections(4);
  base[2].entry = 5;  // entry 5 is copy 1 of entry 1
  CHECK_THROWS(ConnectionTable(base, 4, 4, 1.6), "already a copy");
  CHECK_THROWS(ConnectionTable(base_connections(4), 3, 4, 1.6), "1 or 4 copies");
}

// Independent of symmetric_copy: copy r places every source point where the
// base places it, turned by r quarter turns about the tile centre, and its
// edit is the base's edit turned; entry and exit indices move by r sides.
TEST(copies_are_the_base_turned_about_the_centre) {
  const int base_count = 4;
  const double size = 1.6, c0 = size / 2;
  const std::vector<FoundConnection> base = base_connections(base_count);
  const ConnectionTable table(base, 4, base_count, size);
  for (int r = 1; r < 4; ++r) {
    const double a = r * M_PI / 2;
    for (size_t k = 0; k < base.size(); ++k) {
      const FoundConnection& b = base[k];
      const FoundConnection f = table.connection(static_cast<size_t>(r) * base.size() + k);
      CHECK(f.entry == b.entry + r * base_count);
      CHECK(f.exit % base_count == b.exit % base_count && f.exit / base_count == (b.exit / base_count + r) % 4);
      CHECK_NEAR(f.dx, std::cos(a) * b.dx - std::sin(a) * b.dy, 1e-12);
      CHECK_NEAR(f.dy, std::sin(a) * b.dx + std::cos(a) * b.dy, 1e-12);
      for (size_t i = 0; i < b.runs.size(); ++i) {
        const PlacedRun &u = b.runs[i], &v = f.runs[i];
        CHECK_NEAR(v.theta, u.theta + a, 1e-12);
        for (const double x : {-0.7, 0.0, 1.9})
          for (const double y : {-0.4, 0.3}) {
            const double bx = std::cos(u.theta) * x - std::sin(u.theta) * y + u.tx - c0;
            const double by = std::sin(u.theta) * x + std::cos(u.theta) * y + u.ty - c0;
            CHECK_NEAR(std::cos(v.theta) * x - std::sin(v.theta) * y + v.tx, std::cos(a) * bx - std::sin(a) * by + c0, 1e-9);
            CHECK_NEAR(std::sin(v.theta) * x + std::cos(v.theta) * y + v.ty, std::sin(a) * bx + std::cos(a) * by + c0, 1e-9);
          }
      }
    }
  }
}
