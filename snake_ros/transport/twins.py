"""
The serialised twins of the object path: one signature and one documentation for both.

A node swaps the encoders of :mod:`snake_ros.transport.encode` for the builders of
:mod:`snake_ros.transport.messages`, and the decoders of
:mod:`snake_ros.transport.decode` for the parsers of :mod:`snake_ros.transport.parse`
(:class:`~snake_ros.transport.wire.Codec`): each pair takes the same arguments (a
decoder the bytes where its twin takes the message) and gives the same values. So the
documentation of the parameters and results is written once, on the object path, and
the serialised twin's is made from it here; :func:`encoder_of` also refuses an encoder
whose parameters differ from its builder's.
"""

import inspect
from typing import Callable


def section(doc: str, name: str) -> str:
    """
    Return the numpydoc section ``name`` of ``doc``: heading, underline and body.

    Parameters
    ----------
    doc : str
        A numpydoc docstring (indented as in the source, or cleaned).
    name : str
        The section's heading, e.g. ``'Parameters'``.

    Returns
    -------
    str
        The section's lines, cleaned of the docstring's indentation, ending in one
        blank line; ``''`` if ``doc`` has no such section.

    """
    lines = inspect.cleandoc(doc).split('\n')
    heads = [i for i in range(len(lines) - 1)
             if lines[i] and not lines[i].startswith(' ')
             and lines[i + 1] == '-' * len(lines[i])]
    for k, i in enumerate(heads):
        if lines[i] == name:
            end = heads[k + 1] if k + 1 < len(heads) else len(lines)
            return '\n'.join(lines[i:end]).rstrip() + '\n\n'
    return ''


def _summary(func):
    return inspect.cleandoc(func.__doc__).split('\n\n')[0]


def _parameters(func):
    return [(p.name, p.kind, p.default) for p in inspect.signature(func).parameters.values()]


def encoder_of(build: Callable) -> Callable:
    """
    Return a decorator that makes an encoder the serialised twin of the builder ``build``.

    The decorated function keeps its summary line; its docstring gets ``build``'s
    Parameters section and a Returns section of the bytes (plain CDR).

    Parameters
    ----------
    build : callable
        A message builder of :mod:`snake_ros.transport.messages`.

    Returns
    -------
    callable
        The decorator; it returns the encoder itself, and raises TypeError if the
        encoder's parameters (names, kinds, defaults) are not ``build``'s.

    """
    def decorate(encode):
        if _parameters(encode) != _parameters(build):
            raise TypeError(f'{encode.__name__} does not take the parameters of '
                            f'{build.__name__}')
        if build.__doc__ is not None and encode.__doc__ is not None:  # not python -OO
            encode.__doc__ = (
                f'{_summary(encode)}\n\n{section(build.__doc__, "Parameters")}Returns\n'
                f'-------\nbytes\n    The CDR of the message of :func:`~{build.__module__}.'
                f'{build.__name__}`, as ``serialize_message`` writes it: plain '
                'little-endian CDR (XCDR1) with its encapsulation header.\n')
        return encode
    return decorate


def decoder_doc(read: Callable, msg_type: type, fallback: Callable) -> str:
    """
    Return the docstring of the decoder of ``msg_type`` bytes that ``fallback`` parses as objects.

    Parameters
    ----------
    read : callable
        The decoder's reader of plain CDR, ``read(data, *args)``: its summary line is
        the docstring's.
    msg_type : type
        The message class of the bytes.
    fallback : callable
        The parser of :mod:`snake_ros.transport.parse`, ``fallback(msg, *args)``:
        its other parameters, its Returns and the reasons of its Raises are the
        decoder's.

    Returns
    -------
    str
        The numpydoc docstring; ``read``'s own if ``fallback`` has none.

    """
    if fallback.__doc__ is None or read.__doc__ is None:
        return read.__doc__
    params = section(fallback.__doc__, 'Parameters').split('\n')[2:]
    others = next((i for i, line in enumerate(params[1:], 1)
                   if line and not line.startswith(' ')), len(params))
    package = msg_type.__module__.split('.')[0]
    raises = 'As :func:`~{}.{}`, or for'.format(fallback.__module__, fallback.__name__) \
        if section(fallback.__doc__, 'Raises') else 'For'
    rest = '\n'.join(params[others:]).rstrip()
    return (f'{_summary(read)}\n\nParameters\n----------\ndata : bytes\n'
            f'    A serialised ``{package}/{msg_type.__name__}``.\n'
            + (rest + '\n' if rest else '') + '\n' + section(fallback.__doc__, 'Returns')
            + f'Raises\n------\nConversionError\n    {raises} malformed bytes (cut short, '
            'a length beyond the payload).\n')
