"""The exceptions of the package: one base class, one class per kind of
failure, each also an instance of the built-in exception it resembles (so
``except ValueError`` catches a bad scene key)."""


class MonolayerError(Exception):
    """Base class of every error this package raises."""

    def __init__(self, message, **attrs):
        super().__init__(message)
        for name, value in attrs.items():
            setattr(self, name, value)


class SceneError(MonolayerError, ValueError):
    """A scene cannot be read: an unknown built-in name, a malformed scene
    file or override, a parameter out of range. The message is the command
    line's; ``key`` and ``line`` name the scene-file key and line when the
    error has them (else ``None``)."""

    key = None
    line = None


class RunError(MonolayerError, RuntimeError):
    """A run failed (a step did not converge, an output could not be
    written, the folder is taken, the scene needs more memory or disk than
    there is). ``step`` is the step it stopped at when known, ``out`` its
    folder: the folder's ``manifest.json`` says ``failed`` and why."""

    step = None
    out = None


class NetworkError(MonolayerError, ValueError):
    """A bar network is ill-formed: a node index out of range, an array of
    the wrong shape, a law with a missing or unknown parameter."""


class ConvergenceError(MonolayerError, RuntimeError):
    """Newton did not converge. ``history`` holds ``‖g‖₂`` of every
    iteration; the network's positions hold the last accepted iterate."""

    history = None
