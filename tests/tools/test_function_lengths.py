"""scripts/function_lengths.py counts what a reader sees as one function:
lambdas and blocks inside it count towards it, braces in comments and
literals do not, constructors with initialiser lists and const members are
functions, namespaces, classes and initialisers are not."""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "function_lengths.py"

SOURCE = r'''
namespace mp {
struct Table {
  int size() const { return n; }
  int n = 0;
};
const int kList[] = {1, 2, 3};

Table::Table(int a, int b)
    : n(a),
      m{b}, k{a} {
  auto f = [&](int x) {
    return x + 1;
  };
  // a comment with a brace {
  const char* s = "}}}";
  char c = '{';
  for (int i = 0; i < 3; ++i) {
    n += f(i);
  }
}

int Table::long_one(int k) const {
  if (k > 0) {
    return 1;
  }
  return 0;
}
}  // namespace mp
'''


def load():
    spec = importlib.util.spec_from_file_location("function_lengths", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_functions_found_with_their_lengths(tmp_path):
    path = tmp_path / "table.cpp"
    path.write_text(SOURCE)
    found = {name: (line, length) for name, line, length in load().functions(path)}
    assert set(found) == {"size", "Table::Table", "Table::long_one"}
    lines = SOURCE.splitlines()
    ctor = next(i for i, l in enumerate(lines, 1) if l.startswith("Table::Table"))
    assert found["Table::Table"] == (ctor, 13)  # signature line to the closing brace, lambda and loop included
    assert found["Table::long_one"][1] == 6
    assert found["size"][1] == 1


def test_cli_lists_only_the_long_ones(tmp_path):
    (tmp_path / "table.cpp").write_text(SOURCE)
    done = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "--over", "10"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    out = done.stdout.splitlines()
    assert len(out) == 2 and "Table::Table" in out[0] and out[0].split()[0] == "13"
    assert out[-1].startswith("1 of 3 functions over 10 lines")
