"""
Numpydoc sections and type hints of the public API of snake_ros.core and snake_ros.transport.

Walks every public module of the two packages (and their subpackages) and every
public function, class and method defined there: a name in the module's
``__all__``, or any name not starting with ``_``, whose object was defined in that
module (imports from elsewhere are checked where they are defined). numba kernels
are checked through their Python function. For each one:

* a docstring;
* a ``Parameters`` section if it takes parameters (``self`` and ``cls`` aside), naming
  every one of them (a class: its ``__init__``'s, in the class or ``__init__``
  docstring);
* a ``Returns`` (or ``Yields``) section if it returns something: a ``return`` with a
  value or a ``yield`` in its own body, or a return annotation other than None;
* type hints on every parameter, and on the return when it returns something.

Properties are documented as attributes (no sections). ``inspect`` and ``ast`` only:
no numpydoc dependency.
"""

import ast
import importlib
import inspect
import pkgutil
import textwrap


PACKAGES = ('snake_ros.core', 'snake_ros.transport')

SECTION_UNDERLINE = '-'


def _modules():
    names = []
    for pkg_name in PACKAGES:
        pkg = importlib.import_module(pkg_name)
        names.append(pkg_name)
        for info in pkgutil.walk_packages(pkg.__path__, pkg_name + '.'):
            if not any(part.startswith('_') for part in info.name.split('.')):
                names.append(info.name)
    return sorted(names)


def _python_function(obj):
    """Return the Python function behind ``obj`` (a numba dispatcher, lru_cache...), or None."""
    obj = getattr(obj, 'py_func', obj)
    if isinstance(obj, (staticmethod, classmethod)):
        obj = obj.__func__
    if inspect.isfunction(obj) or hasattr(obj, '__wrapped__'):
        return obj
    return None


def _defined_in(obj, module_name):
    return getattr(getattr(obj, 'py_func', obj), '__module__', None) == module_name


def _public_objects(module):
    """(qualified name, object) of the public functions, classes and methods of ``module``."""
    names = set(getattr(module, '__all__', ()))
    names |= {n for n in vars(module) if not n.startswith('_')}
    out = []
    for name in sorted(names):
        obj = getattr(module, name, None)
        if obj is None or not _defined_in(obj, module.__name__):
            continue
        if inspect.isclass(obj):
            out.append((f'{module.__name__}.{name}', obj))
            for attr, member in vars(obj).items():
                if attr.startswith('_') or isinstance(member, property):
                    continue
                if _python_function(member) is not None:
                    out.append((f'{module.__name__}.{name}.{attr}', getattr(obj, attr)))
        elif _python_function(obj) is not None:
            out.append((f'{module.__name__}.{name}', obj))
    return out


def _sections(doc):
    """Section name -> its lines (without heading and underline)."""
    lines = inspect.cleandoc(doc).split('\n')
    heads = [i for i in range(len(lines) - 1)
             if lines[i].strip() and not lines[i].startswith(' ')
             and set(lines[i + 1].strip()) == {SECTION_UNDERLINE}
             and len(lines[i + 1].strip()) == len(lines[i].strip())]
    return {lines[i].strip(): lines[i + 2:(heads[k + 1] if k + 1 < len(heads) else None)]
            for k, i in enumerate(heads)}


def _documented_names(lines):
    """Parameter names of a Parameters section: ``a, b : type`` and ``*args`` entries."""
    names = set()
    for line in lines:
        if line.strip() and not line.startswith(' '):
            head = line.split(' : ')[0]
            names |= {n.strip().lstrip('*') for n in head.split(',')}
    return names


def _parameters(func, skip_first):
    params = list(inspect.signature(func).parameters.values())
    if skip_first and params and params[0].name in ('self', 'cls'):
        params = params[1:]
    return params


class _Returns(ast.NodeVisitor):
    """Whether a function's own body returns a value or yields (nested scopes aside)."""

    def __init__(self):
        self.found = False

    def visit_Return(self, node):  # noqa: N802 - ast.NodeVisitor's naming
        if node.value is not None and not (isinstance(node.value, ast.Constant)
                                           and node.value.value is None):
            self.found = True

    def visit_Yield(self, node):  # noqa: N802
        self.found = True

    visit_YieldFrom = visit_Yield  # noqa: N815

    def _skip(self, node):
        pass

    visit_FunctionDef = visit_AsyncFunctionDef = visit_Lambda = visit_ClassDef = _skip  # noqa


def _returns_something(func):
    source_func = inspect.unwrap(getattr(func, 'py_func', func))
    annotation = inspect.signature(func).return_annotation
    if annotation is not inspect.Signature.empty:
        return annotation not in (None, 'None')
    try:
        source = textwrap.dedent(inspect.getsource(source_func))
    except (OSError, TypeError):
        return False
    tree = ast.parse(source).body[0]
    visitor = _Returns()
    for stmt in tree.body:
        visitor.visit(stmt)
    return visitor.found


def _function_problems(func, skip_first):
    doc = inspect.getdoc(func)
    if not doc:
        return ['no docstring']
    problems = []
    sections = _sections(doc)
    params = _parameters(func, skip_first)
    if params:
        if 'Parameters' not in sections:
            problems.append('no Parameters section')
        else:
            missing = [p.name for p in params
                       if p.name not in _documented_names(sections['Parameters'])]
            if missing:
                problems.append(f'Parameters does not name {", ".join(missing)}')
    if _returns_something(func) and not {'Returns', 'Yields'} & set(sections):
        problems.append('no Returns section')
    return problems


def _class_problems(cls):
    if not inspect.getdoc(cls) or cls.__doc__ is None:
        return ['no docstring']
    init = vars(cls).get('__init__')
    if issubclass(cls, tuple) and hasattr(cls, '_fields'):  # a NamedTuple
        names = list(cls._fields)
    elif init is None or _python_function(init) is None:
        names = []
    else:
        names = [p.name for p in _parameters(init, True)]
    if not names:
        return []
    docs = [cls.__doc__] + ([init.__doc__] if init is not None and init.__doc__ else [])
    documented = set()
    for doc in docs:
        sections = _sections(doc)
        for name in ('Parameters', 'Attributes'):
            documented |= _documented_names(sections.get(name, []))
    if not documented:
        return ['no Parameters section (class or __init__ docstring)']
    missing = [n for n in names if n not in documented]
    return [f'Parameters does not name {", ".join(missing)}'] if missing else []


def _hint_problems(func, skip_first):
    problems = [f'no type hint on {p.name}' for p in _parameters(func, skip_first)
                if p.annotation is inspect.Parameter.empty]
    if (inspect.signature(func).return_annotation is inspect.Signature.empty
            and _returns_something(func)):
        problems.append('no return type hint')
    return problems


def _walk():
    for module_name in _modules():
        module = importlib.import_module(module_name)
        for qualname, obj in _public_objects(module):
            yield qualname, obj


CASES = list(_walk())


def test_numpydoc_sections():
    """Every public function, class and method: a docstring with its sections."""
    problems = []
    for qualname, obj in CASES:
        found = _class_problems(obj) if inspect.isclass(obj) else _function_problems(obj, True)
        problems += [f'{qualname}: {p}' for p in found]
    assert not problems, 'numpydoc sections missing:\n' + '\n'.join(problems)


def test_type_hints():
    """Every public function and method: hints on its parameters and its result."""
    problems = []
    for qualname, obj in CASES:
        if not inspect.isclass(obj):
            problems += [f'{qualname}: {p}' for p in _hint_problems(obj, True)]
    assert not problems, 'type hints missing:\n' + '\n'.join(problems)


def test_the_walk_finds_the_api():
    """The walk is not empty: it sees functions, classes, methods and numba kernels."""
    names = {name for name, _ in CASES}
    assert {'snake_ros.core.averaging.k_delta', 'snake_ros.core.plant.Plant',
            'snake_ros.core.plant.Plant.step', 'snake_ros.transport.convert.ns_to_stamp',
            'snake_ros.transport.wire.codec', 'snake_ros.core.periods.window_average',
            'snake_ros.core.metrics.evaluate_gait', 'snake_ros.core.metrics.GaitMetrics',
            'snake_ros.core.collision.reference_clearance',
            'snake_ros.core.collision.Clearance.to_dict'} <= names
    assert any(n.startswith('snake_ros.core.kernels.') for n in names)


def test_the_checks_can_fail():
    """A function without sections, and one that names the wrong parameter, are caught."""
    def bare(a: int) -> int:
        return a

    def wrong(a: int, b: int) -> int:
        return a + b

    def unhinted(a, b: int):
        return a + b

    bare.__doc__ = 'Do something.'
    sections = """
        Do something.

        Parameters
        ----------
        {}

        Returns
        -------
        int
    """
    wrong.__doc__ = sections.format('a : int\n            A.')
    unhinted.__doc__ = sections.format('a, b : int\n            A and B.')
    assert _function_problems(bare, True) == ['no Parameters section', 'no Returns section']
    assert _function_problems(wrong, True) == ['Parameters does not name b']
    assert _function_problems(unhinted, True) == []
    assert _hint_problems(unhinted, True) == ['no type hint on a', 'no return type hint']
