"""What crayon-vtk tells its user: errors, warnings and the package logger.

Every error raised on bad input derives from :class:`CrayonError`; every warning it issues
derives from :class:`CrayonWarning` and is issued by :func:`warn`, which points it at the
user's line (the first caller outside the package), not at crayon-vtk's own code.
Modules log on ``logging.getLogger(__name__)``, children of the ``crayon_vtk`` logger, which
has a :class:`logging.NullHandler` (the library convention: nothing is printed unless the
application configures logging).
"""

import logging
import os
import sys
import warnings

#: The package logger: the parent of every module's ``logging.getLogger(__name__)``.
logger = logging.getLogger("crayon_vtk")
logger.addHandler(logging.NullHandler())


class CrayonError(ValueError):
    """Base of every error crayon-vtk raises on bad input."""


class InvalidMeshError(CrayonError):
    """The mesh cannot be turned into a usable triangle surface."""


class InvalidStrokeError(CrayonError):
    """A stroke or paint call is malformed or touches no part of the model."""


class InvalidLightError(CrayonError):
    """A light has out-of-range or non-finite parameters, or is not a spotlight-compatible type."""


class InvalidMaterialError(CrayonError):
    """Material coefficients are negative, non-finite or otherwise unusable."""


class LightFileError(CrayonError):
    """A lights JSON file is malformed, of the wrong version or out of range."""


class BackendUnavailableError(CrayonError):
    """The requested objective backend cannot run here (e.g. no OpenGL 4 context)."""


class SolveError(CrayonError):
    """A solve cannot start (e.g. no strokes) or failed; the lights are left unchanged."""


class InvalidArgumentError(CrayonError):
    """An argument has the wrong type, shape or value."""


class SolveCancelled(SolveError):
    """The user cancelled a running solve; lights, history and strokes are as they were."""


class InvalidPictureError(CrayonError):
    """A reference picture is unreadable, of the wrong size, non-finite or shows no model."""


class InvalidOptionError(InvalidArgumentError):
    """A solve option is unknown, of the wrong type or outside its allowed range."""


class WebMessageError(InvalidArgumentError):
    """A web page's message (event, size, state write, RPC call) is malformed or not allowed."""


class ExportError(CrayonError):
    """A rig cannot be written in the asked format.

    For example a subtractive light, which glTF and path tracers cannot carry; the message
    names the lights and what to do.
    """


class CrayonWarning(UserWarning):
    """Base of every warning crayon-vtk issues (``warnings.simplefilter("ignore", ...)``)."""


class SceneWarning(CrayonWarning):
    """Something in the scene is modelled approximately; the message says what to do."""


class SolveWarning(CrayonWarning):
    """A solve ended short of what was asked.

    Its threshold was missed, strokes are unmet, a merge raised f, or its rig was rejected: one
    warning per entry of ``SolveResult.warnings``.
    """


#: A frame in a file under this folder is the package's own: a warning skips it.
_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__)) + os.sep


def _is_bootstrap(filename: str) -> bool:
    """Whether a frame of ``filename`` is importlib's, which ``warnings.warn`` does not count."""
    return "importlib" in filename and "_bootstrap" in filename


def _user_stacklevel() -> int:
    """The ``stacklevel`` for the ``warnings.warn`` in :func:`warn` that names the first frame
    outside crayon-vtk (the outermost one on a thread that runs only package code)."""
    frame = sys._getframe(2)  # warn's caller: stacklevel 2
    level = 2
    while frame.f_back is not None and (
        frame.f_code.co_filename.startswith(_PACKAGE_DIR) or _is_bootstrap(frame.f_code.co_filename)
    ):
        frame = frame.f_back
        level += not _is_bootstrap(frame.f_code.co_filename)
    return level


def warn(message: str, category: type[Warning] = CrayonWarning) -> None:
    """Issue ``message`` as a ``category`` warning attributed to the user's line.

    The warning names the first frame outside the crayon_vtk package, so the printed file
    and line are the user's and ``warnings`` filters match the user's module (Python 3.12's
    ``skip_file_prefixes``, counted by hand on 3.10 and 3.11).

    Parameters
    ----------
    message : str
    category : type of Warning, default CrayonWarning
    """
    if sys.version_info >= (3, 12):
        warnings.warn(message, category, skip_file_prefixes=(_PACKAGE_DIR,))
    else:
        warnings.warn(message, category, stacklevel=_user_stacklevel())


class EnvironmentUnavailableError(CrayonError):
    """What a command needs from this machine is missing or refused: a display, a free port,
    a writable output folder, an optional extra (``crayon-vtk`` exits with status 4)."""
