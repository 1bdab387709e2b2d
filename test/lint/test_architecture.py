"""The rooms of the package and the one-way flow between them (docs/architecture.md).

Read from the source with ``ast`` (every import, also those inside functions): which
rooms a room imports, that no module imports another room's private names or
modules, and that the module graph has no cycle (importing ``a.b.c`` runs
``a/__init__`` and ``a/b/__init__`` first, so those count as imported too).
"""

import ast
import collections

import pytest
from repo_paths import REPO

PACKAGE = REPO / 'snake_ros'

# room -> the other rooms it may import (docs/architecture.md, "The rule")
ALLOWED = {
    'core': set(),
    'transport': {'core'},
    'recording': {'core', 'transport'},
    'nodes': {'core', 'transport', 'recording'},
    'analysis': {'core', 'transport', 'recording', 'cli.args'},
    'reproduce': {'core', 'analysis', 'cli.args', 'cli.options', 'cli.app'},
    'optimize': {'core', 'analysis', 'reproduce', 'cli.args', 'cli.options', 'cli.app'},
    'cli': {'core', 'transport', 'recording', 'nodes', 'analysis', 'reproduce', 'optimize'},
}


def _modules():
    mods = {}
    for path in sorted(PACKAGE.rglob('*.py')):
        parts = list(path.relative_to(REPO).with_suffix('').parts)
        if parts[-1] == '__init__':
            parts = parts[:-1]
        mods['.'.join(parts)] = path
    return mods


def _imports(mods):
    """{module: {(imported module, name or None)}} of the package's own imports."""
    out = collections.defaultdict(set)
    for name, path in mods.items():
        package = name if path.name == '__init__.py' else name.rsplit('.', 1)[0]
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split('.')[:len(package.split('.')) - (node.level - 1)]
                    target = '.'.join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ''
                if target.split('.')[0] != 'snake_ros':
                    continue
                for alias in node.names:
                    full = f'{target}.{alias.name}'
                    out[name].add((full, None) if full in mods else (target, alias.name))
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split('.')[0] == 'snake_ros':
                        out[name].add((alias.name, None))
    return out


MODULES = _modules()
IMPORTS = _imports(MODULES)


def _room(module):
    parts = module.split('.')
    return parts[1] if len(parts) > 1 else ''


def _allowed(room, target):
    other = _room(target)
    if other == room:
        return True
    allowed = ALLOWED.get(room, set())
    return other in allowed or '.'.join(target.split('.')[1:3]) in allowed


def test_the_walk_finds_the_rooms():
    assert set(ALLOWED) <= {_room(m) for m in MODULES}
    assert sum(len(v) for v in IMPORTS.values()) > 100


@pytest.mark.parametrize('room', sorted(ALLOWED))
def test_a_room_imports_only_the_rooms_below(room):
    wrong = sorted(f'{m} imports {t}' for m, targets in IMPORTS.items() if _room(m) == room
                   for t, _ in targets if not _allowed(room, t))
    assert not wrong, '\n'.join(wrong)


def test_no_private_names_across_modules():
    wrong = []
    for module, targets in IMPORTS.items():
        for target, name in targets:
            private_module = any(p.startswith('_') and p != '__main__'
                                 for p in target.split('.')[1:])
            if private_module and _room(target) != _room(module):
                wrong.append(f'{module} imports the private module {target}')
            if name is not None and name.startswith('_'):
                wrong.append(f'{module} imports {target}.{name}')
    assert not wrong, '\n'.join(sorted(wrong))


def _graph():
    """Module -> the modules importing it runs (its targets and their packages)."""
    graph = {}
    for module in MODULES:
        runs = set()
        for target, _ in IMPORTS.get(module, ()):
            parts = target.split('.')
            runs.update('.'.join(parts[:k]) for k in range(2, len(parts) + 1))
        runs.discard(module)
        # a package's own __init__ runs before its modules: not an edge back into it
        graph[module] = {t for t in runs if t in MODULES and not module.startswith(t + '.')}
    return graph


def _cycles(graph):
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_no_import_cycles():
    assert not _cycles(_graph())


def test_the_cycle_check_finds_a_cycle():
    assert _cycles({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': set()}) == [['a', 'b', 'c']]
