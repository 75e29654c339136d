"""The machine's host port: its command and response streams, and its two status signals.

The one place the port's signature is written.  A ``Machine`` and a ``ModuleArray`` have
the whole port (``machine_port()``: ``cmd``, ``rsp``, ``busy``, ``done``), the controller its
two streams (``host_streams()``), and the serial link, which faces the machine from the
other side, their mirror image (``host_streams(flipped=True)``).  The words on the streams
are ``machine.protocol``'s.
"""

from amaranth import unsigned
from amaranth.lib import data, stream
from amaranth.lib.wiring import In, Out

from machine.protocol import WORD_BITS

__all__ = ["RSP_LAYOUT", "host_streams", "machine_port"]

#: payload of the response stream: a word and whether it ends its response packet
RSP_LAYOUT = data.StructLayout({"data": unsigned(WORD_BITS), "last": unsigned(1)})


def host_streams(flipped=False):
    """``{"cmd": In(stream of words), "rsp": Out(stream of RSP_LAYOUT)}`` as a machine sees
    them (``flipped``: as the host side does)."""
    members = {"cmd": In(stream.Signature(WORD_BITS)), "rsp": Out(stream.Signature(RSP_LAYOUT))}
    return {name: m.flip() for name, m in members.items()} if flipped else members


def machine_port():
    """A whole machine's host port: the two streams, ``busy`` and the ``done`` strobe."""
    return {**host_streams(), "busy": Out(1), "done": Out(1)}
