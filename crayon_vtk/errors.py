"""Error classes: every error raised on bad input derives from :class:`CrayonError`."""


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
