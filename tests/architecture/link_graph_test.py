#!/usr/bin/env python3
"""docs/architecture.md's library table == the link graph CMake builds.

--graph is the file tests/architecture/CMakeLists.txt generates: one line per lodge library (and
the executables `lodge`, `lodge-coordinator`, `lodge-worker`): name, source folder and the
target's direct LINK_LIBRARIES (PUBLIC and PRIVATE). For every row of the table under
"## Libraries" the first name in the `library` cell is the target checked, the "depends on" cell must name
exactly the target's direct lodge libraries and its external libraries (the EXTERNAL map below
gives each CMake target the name the table uses). Every library outside tests/ needs a row,
and no row may depend on a row below it (the one-way order of the table). Exit 0 when all
holds; else one line per mismatch and exit 1.
"""
import argparse
import re
import sys

# CMake link item -> the name docs/architecture.md uses. None: not a dependency worth a word
# (build flags, the thread library).
EXTERNAL = {
    "Eigen3::Eigen": "Eigen",
    "spdlog::spdlog": "spdlog",
    "fmt::fmt": "fmt",
    "OpenSSL::Crypto": "OpenSSL",
    "OpenSSL::SSL": "OpenSSL",
    "nlohmann_json::nlohmann_json": "nlohmann_json",
    "PkgConfig::LIBZIP": "libzip",
    "PkgConfig::YAML": "libyaml",
    "PkgConfig::SLEEF": "SLEEF",
    "PkgConfig::SNDFILE": "libsndfile",
    "SQLite::SQLite3": "SQLite",
    "protobuf::libprotobuf": "protobuf",
    "cppzmq": "cppzmq",
    "CLI11::CLI11": "CLI11",
    "OpenMP::OpenMP_CXX": "OpenMP",
    "Threads::Threads": None,
    "lodge_warnings": None,
    "lodge_options": None,
}


def external_name(item):
    if item in EXTERNAL:
        return EXTERNAL[item]
    if re.search(r"libdnnl\.", item):
        return "oneDNN"
    return "?" + item


def lodge_name(item):
    """'lodge::base' / 'lodge_base' -> 'base'; executables keep their name; else None."""
    m = re.fullmatch(r"lodge(?:::|_)(\w+)", item)
    if m and item not in ("lodge_warnings", "lodge_options"):
        return m.group(1)
    return None


def read_graph(path):
    graph = {}
    for line in open(path, encoding="utf-8"):
        line = line.rstrip("\n")
        if not line:
            continue
        name, folder, links = line.split("\t")
        graph[name] = (folder, [x for x in links.split("|") if x])
    return graph


def split_top(cell):
    """Comma-separated items, ignoring commas inside parentheses."""
    items, depth, cur = [], 0, ""
    for ch in cell:
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(cur)
            cur = ""
            continue
        if depth == 0 and ch not in "()":
            cur += ch
    items.append(cur)
    return [re.sub(r"\s+", " ", i).strip().strip("`") for i in items if i.strip()]


def read_table(path):
    rows = []
    in_section = False
    for line in open(path, encoding="utf-8"):
        if line.startswith("## "):
            in_section = line.startswith("## Libraries")
            continue
        if not in_section or not line.startswith("|") or line.startswith("|---"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0] == "folder":
            continue
        names = re.findall(r"`([^`]+)`", cells[1])
        if names:
            rows.append((names, names[0], split_top(cells[2])))
    return rows


# Executables that must not reach these external libraries through any chain of lodge
# libraries: a worker runs windows and writes no files, so it links neither the converter's
# readers nor the exporters' zip writer (docs/architecture.md, common/motion_export).
FORBIDDEN_TRANSITIVE = {"lodge-worker": {"libzip", "libyaml"}}


def transitive_external(graph, name):
    """The external names `name` reaches through its lodge libraries."""
    seen, stack, found = set(), [name], set()
    while stack:
        node = stack.pop()
        if node in seen or node not in graph:
            continue
        seen.add(node)
        for item in graph[node][1]:
            ln = lodge_name(item)
            if ln is not None:
                stack.append("lodge::" + ln)
                continue
            ext = external_name(item)
            if ext is not None:
                found.add(ext)
    return found


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--graph", required=True)
    ap.add_argument("--doc", required=True)
    args = ap.parse_args()
    graph = read_graph(args.graph)
    rows = read_table(args.doc)
    errors = []
    if not rows:
        errors.append(f"{args.doc}: no library table under '## Libraries'")
    short = {}  # table name -> short name used in "depends on"
    for _, name, _ in rows:
        short[name] = lodge_name(name) or name
    known_lodge = set(short.values())
    known_external = {v for v in EXTERNAL.values() if v} | {"oneDNN"}
    order = {short[name]: i for i, (_, name, _) in enumerate(rows)}
    in_table = {n for names, _, _ in rows for n in names}
    for name, (folder, _) in graph.items():
        if not folder.startswith("tests") and name not in in_table:
            errors.append(f"{name} ({folder}/): no row in the library table")
    for _, name, deps in rows:
        if name not in graph:
            errors.append(f"row {name}: no such CMake target")
            continue
        doc_lodge, doc_ext = set(), set()
        for dep in deps:
            word = dep.split(" ")[0]
            if word in known_lodge:
                doc_lodge.add(word)
            elif word in known_external:
                doc_ext.add(word)
            else:
                errors.append(f"row {name}: unknown dependency '{dep}'")
        real_lodge, real_ext = set(), set()
        for item in graph[name][1]:
            ln = lodge_name(item)
            if ln is not None:
                real_lodge.add(ln)
                continue
            ext = external_name(item)
            if ext is None:
                continue
            if ext.startswith("?"):
                errors.append(f"{name}: links {ext[1:]}, which link_graph_test.py's EXTERNAL "
                              "map does not name")
                continue
            real_ext.add(ext)
        for what, doc, real in (("lodge libraries", doc_lodge, real_lodge),
                                ("external libraries", doc_ext, real_ext)):
            if doc != real:
                errors.append(f"row {name}: the table says {what} {sorted(doc)}, CMake links "
                              f"{sorted(real)} (missing from the table: {sorted(real - doc)}; "
                              f"not linked: {sorted(doc - real)})")
        for dep in doc_lodge:
            if dep in order and order[dep] >= order[short[name]]:
                errors.append(f"row {name}: depends on {dep}, which is not above it")
    for exe, forbidden in FORBIDDEN_TRANSITIVE.items():
        if exe in graph:
            reached = transitive_external(graph, exe) & forbidden
            if reached:
                errors.append(f"{exe} links {sorted(reached)} through its libraries")
    for e in errors:
        print("link_graph_test: " + e)
    if errors:
        return 1
    print(f"link_graph_test: {len(rows)} rows match the CMake link graph")
    return 0


if __name__ == "__main__":
    sys.exit(main())
