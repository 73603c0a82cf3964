"""A Ctrl-C that Python could not raise (inside a callback from C) is kept and raised at the next check."""

from __future__ import annotations

import ctypes
import signal
import sys

import pytest

from pinleg.app import interrupts as interrupt


def _from_c(exc: BaseException) -> None:
    """Raise ``exc`` inside a ctypes callback, as numba's compiler would see a Ctrl-C: Python cannot raise it
    through the C frame and reports it to sys.unraisablehook instead."""

    def raising():
        raise exc

    ctypes.CFUNCTYPE(None)(raising)()


def test_a_swallowed_interrupt_is_raised_at_the_next_check(capsys):
    with interrupt.keeping_interrupts():
        _from_c(KeyboardInterrupt())  # the program carries on here
        with pytest.raises(KeyboardInterrupt):
            interrupt.check()
        interrupt.check()  # raised once: the next check passes
    assert capsys.readouterr().err == ""  # nothing printed for it


def test_other_unraisable_errors_still_reach_the_usual_hook(monkeypatch):
    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u.exc_type))
    with interrupt.keeping_interrupts():
        _from_c(ValueError("not an interrupt"))
        interrupt.check()  # nothing kept
    assert seen == [ValueError]


def test_nothing_is_kept_outside_the_block(monkeypatch):
    monkeypatch.setattr(sys, "unraisablehook", lambda u: None)
    with interrupt.keeping_interrupts():
        pass
    _from_c(KeyboardInterrupt())
    interrupt.check()  # the interrupt went to the usual hook, not to pinleg


def _system_error_from(cause: BaseException) -> SystemError:
    """The SystemError CPython raises when a C function returns with ``cause`` pending."""
    try:
        try:
            raise cause
        except BaseException as exc:
            raise SystemError("<built-in method> returned a result with an exception set") from exc
    except SystemError as err:
        return err


def test_an_error_caused_by_an_interrupt_is_an_interrupt():
    assert interrupt.is_interrupt(KeyboardInterrupt())
    assert interrupt.is_interrupt(_system_error_from(KeyboardInterrupt()))
    assert not interrupt.is_interrupt(_system_error_from(ValueError("bad")))
    assert not interrupt.is_interrupt(SystemError("alone"))


def test_sigint_is_ignored_within_the_block_and_handled_as_before_after():
    previous = signal.getsignal(signal.SIGINT)
    with interrupt.ignoring():
        signal.raise_signal(signal.SIGINT)  # dropped
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    assert signal.getsignal(signal.SIGINT) is previous
