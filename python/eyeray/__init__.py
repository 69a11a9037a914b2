"""eyeray: near-infrared eye images with exact analytic ground truth, from Python.

A Scene is a scene file's document with its fields as attributes, under the same names and
in the same units as the JSON (docs/scene-format.md)::

    import eyeray
    scene = eyeray.Scene.load("examples/near-eye.json")
    scene.eyelids.closedness = 0.2
    scene.render.materials.iris_texture = "light"
    result = scene.render(samples_per_pixel=50)
    result.image, result.labels, result.truth["pupil"]["ellipse"]["centre_px"]

Every assignment is checked at once by the same parser as the command line: a misspelt field,
a wrong type or a value out of range raises SceneError naming the field, the value and the
rule, and the scene keeps its previous value. docs/python.md.
"""

import copy
import json
import os
import tempfile

import numpy as np

from . import _eyeray
from ._eyeray import SceneError

__all__ = ["Scene", "RenderResult", "SceneError", "version", "read_exr", "read_png", "write_png"]

version = _eyeray.version


def read_exr(path):
    """The planes of an EXR file eyeray wrote (name -> float32 array); OSError if it cannot."""
    try:
        return _eyeray.read_exr(os.fspath(path))
    except RuntimeError as e:
        raise OSError(f"{path}: {e}") from None


def write_png(path, image):
    """Writes a 2-D uint8 or uint16 array as a grey PNG (8 or 16 bits), atomically."""
    _eyeray.write_png(os.fspath(path), np.asarray(image))


def read_png(path):
    """A grey PNG eyeray wrote, as a uint16 array; OSError if it cannot."""
    try:
        return _eyeray.read_png(os.fspath(path))
    except RuntimeError as e:
        raise OSError(f"{path}: {e}") from None


class RenderResult:
    """What Scene.render() returns: numpy arrays (rows top to bottom) and the truth.

    radiance: float32, mW / (sr mm^2); image: uint8 (the scene's white level); labels: uint8
    (values in docs/rendering.md); eyes: uint8 (0 none, 1 first eye, 2 second); coverage: dict
    of float32 planes by label name, and "glint"; sensor: uint16 digital numbers, or None
    without a sensor; exposure_ms: the sensor's exposure (auto-exposure's), or None; truth:
    the truth file as a dict (docs/ground-truth.md).
    """

    def __init__(self, native):
        self.radiance = native["radiance"]
        self.image = native["image"]
        self.labels = native["labels"]
        self.eyes = native["eyes"]
        self.coverage = native["coverage"]
        self.sensor = native["sensor"]
        self.exposure_ms = native["exposure_ms"]
        self.truth = json.loads(native["truth"])

    def __repr__(self):
        h, w = self.image.shape
        return f"<eyeray.RenderResult {w}x{h}, {len(self.truth['glints'])} glints>"


class _Unset:
    """A field the scene does not set: its default applies (read it resolved from truth())."""

    def __init__(self, path):
        self._path = path


def _where(path):
    return ".".join(map(str, path))


def _plain(value, path):
    """The value as plain JSON data (numpy scalars and arrays, tuples and sections converted);
    anything else, or a number that is not finite, is refused naming the field."""
    if isinstance(value, _Node):
        value = value.to_dict()
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, dict):
        return {str(k): _plain(v, path + [k]) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, path + [i]) for i, v in enumerate(value)]
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float)):
        if isinstance(value, float) and not np.isfinite(value):
            raise SceneError([f"{_where(path)} = {value}: must be a finite number"])
        return value
    raise SceneError([f"{_where(path)}: a {type(value).__name__} is not a scene value (numbers, strings, "
                      "booleans, lists and dicts are)"])


def _refuse_duplicates(pairs):
    keys = [k for k, _ in pairs]
    for k in keys:
        if keys.count(k) > 1:
            raise SceneError([f'the key "{k}" appears twice in one object'])
    return dict(pairs)


def _refuse_constant(name):
    raise SceneError([f"{name} is not a number a scene can hold (JSON has no NaN or Infinity)"])


class _Node:
    """A section of the scene (an object or an array), or a field it does not set, reached by
    attributes or indices."""

    def __init__(self, scene, path):
        object.__setattr__(self, "_scene", scene)
        object.__setattr__(self, "_path", path)

    def _value(self):
        return self._scene._get(self._path)

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        return self._scene._wrap(self._path + [name])

    def __setattr__(self, name, value):
        self._scene._set(self._path + [name], value)

    def __delattr__(self, name):
        self._scene._delete(self._path + [name])

    def __getitem__(self, key):
        value = self._value()
        if isinstance(value, list):
            if not isinstance(key, int) or isinstance(key, bool):
                raise TypeError(f"{_where(self._path)}: an array is indexed by integers")
            if not -len(value) <= key < len(value):
                raise IndexError(f"{_where(self._path)}[{key}]: beyond the array's {len(value)} elements")
            key = key % len(value)
        return self._scene._wrap(self._path + [key])

    def __setitem__(self, key, value):
        self._scene._set(self._path + [key], value)

    def __delitem__(self, key):
        self._scene._delete(self._path + [key])

    def __len__(self):
        value = self._value()
        return len(value) if isinstance(value, (list, dict)) else 0

    def __iter__(self):
        value = self._value()
        if isinstance(value, list):
            return iter([self[i] for i in range(len(value))])
        if isinstance(value, dict):
            return iter(list(value))
        return iter([])

    def __contains__(self, item):
        return item in list(iter(self))

    def append(self, value):
        """Appends to an array section (e.g. scene.leds.append({...}))."""
        current = self._value()
        items = list(current) if isinstance(current, list) else []
        self._scene._set(self._path, items + [value])

    def to_dict(self):
        value = self._value()
        return None if isinstance(value, _Unset) else copy.deepcopy(value)

    def is_set(self):
        return not isinstance(self._value(), _Unset)

    def __bool__(self):
        return self.is_set()

    def __eq__(self, other):
        mine = self.to_dict()
        try:
            return mine == _plain(other, self._path)  # tuples and numpy values as lists and numbers
        except SceneError:
            return False

    def __repr__(self):
        if not self.is_set():
            return f"<eyeray field {_where(self._path)}: not set, its default applies>"
        return f"<eyeray section {_where(self._path)}: {json.dumps(self._value())}>"


class _CallableNode(_Node):
    """A section that is also an action of the scene (render, truth)."""

    def __init__(self, scene, path, action):
        super().__init__(scene, path)
        object.__setattr__(self, "_action", action)

    def __call__(self, *args, **kwargs):
        return self._action(*args, **kwargs)


def _threads(threads):
    if threads is None:
        return None
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or not 1 <= int(threads) <= 1024:
        raise ValueError(f"threads = {threads!r}: must be an integer in [1, 1024] (or None: all cores)")
    return int(threads)


class Scene:
    """A scene: its fields as attributes (scene.eye.pupil_radius_mm), checked as they are set.

    Each assignment runs the scene parser's checks (names, types, ranges); render(), truth()
    and validate() also build the scene (the lids at the gaze, the face, a motion's keys).
    Several changes that are only valid together go in one `with scene.changes():` block,
    checked when it ends (and undone together when they are refused).
    """

    def __init__(self, document=None, base_directory="."):
        object.__setattr__(self, "_document", {} if document is None else _plain(document, []))
        object.__setattr__(self, "_base_directory", os.path.abspath(str(base_directory)))
        object.__setattr__(self, "_deferred", 0)
        self.validate()

    # -- files ----------------------------------------------------------------------------
    @classmethod
    def load(cls, path):
        """Reads a scene file as the command line does (a repeated key, NaN or Infinity is
        refused); relative file names in it are relative to its directory."""
        with open(path) as f:
            try:
                document = json.load(f, object_pairs_hook=_refuse_duplicates, parse_constant=_refuse_constant)
            except json.JSONDecodeError as e:
                raise SceneError([f"{path}: not valid JSON: {e}"]) from None
        return cls(document, os.path.dirname(os.path.abspath(path)))

    @classmethod
    def from_dict(cls, document, base_directory="."):
        """A scene from a dict; relative file names in it are taken from base_directory (made
        absolute now)."""
        return cls(document, base_directory)

    def to_dict(self):
        return copy.deepcopy(self._document)

    def to_json(self):
        return json.dumps(self._document, indent=2)

    def save(self, path):
        """Writes the scene file (under a temporary name, then renamed: never half written).
        Relative file names (the iris and sclera images, a head mesh) are rewritten relative to the new
        file's directory, so that the saved scene finds the same files."""
        directory = os.path.dirname(os.path.abspath(path))
        document = copy.deepcopy(self._document)
        for section, key in (("render", ("materials", "iris_image")), ("render", ("materials", "sclera_image")),
                             ("head_mesh", ("file",))):
            node = document.get(section)
            for k in key[:-1]:
                node = node.get(k) if isinstance(node, dict) else None
            if isinstance(node, dict) and isinstance(node.get(key[-1]), str) and not os.path.isabs(node[key[-1]]):
                node[key[-1]] = os.path.relpath(os.path.join(self._base_directory, node[key[-1]]), directory)
        handle, temporary = tempfile.mkstemp(dir=directory, prefix="." + os.path.basename(path) + ".tmp.")
        try:
            with os.fdopen(handle, "w") as f:
                f.write(json.dumps(document, indent=2) + "\n")
            mask = os.umask(0)
            os.umask(mask)
            os.chmod(temporary, 0o666 & ~mask)  # as an ordinary new file, not mkstemp's 0600
            os.replace(temporary, path)
        except BaseException:
            if os.path.exists(temporary):
                os.remove(temporary)
            raise

    # -- the work ---------------------------------------------------------------------------
    def validate(self):
        """Checks the scene as `eyeray validate` does; SceneError lists every problem."""
        _eyeray.validate(json.dumps(self._document), self._base_directory)

    def changes(self):
        """A block of assignments checked together when it ends; refused, all are undone."""
        return _Changes(self)

    # The scene has sections named render and truth, and the scene renders and gives its
    # truth: scene.render and scene.truth are both the section (scene.render.samples_per_pixel
    # = 50) and, called, the action (scene.render(), scene.truth()).
    @property
    def render(self):
        """Called: renders the scene (and its sensor frame, with a sensor), see RenderResult;
        render(samples_per_pixel=None, seed=None, threads=None). Else the scene's render section."""
        return _CallableNode(self, ["render"], self._render)

    @property
    def truth(self):
        """Called: the ground truth without rendering, as the truth file's dict. Else the
        scene's truth section (contour points and the like)."""
        return _CallableNode(self, ["truth"], self._truth)

    def _truth(self):
        return json.loads(_eyeray.truth(json.dumps(self._document), self._base_directory))

    def _render(self, samples_per_pixel=None, seed=None, threads=None):
        document = copy.deepcopy(self._document)
        if samples_per_pixel is not None:
            document.setdefault("render", {})["samples_per_pixel"] = _plain(samples_per_pixel, ["samples_per_pixel"])
        if seed is not None:
            document.setdefault("render", {})["seed"] = _plain(seed, ["seed"])
        return RenderResult(_eyeray.render(json.dumps(document), self._base_directory, _threads(threads)))

    # -- fields ---------------------------------------------------------------------------
    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        return self._wrap([name])

    def __setattr__(self, name, value):
        self._set([name], value)

    def __delattr__(self, name):
        self._delete([name])

    def __repr__(self):
        return f"<eyeray.Scene {json.dumps(self._document)[:200]}>"

    def _get(self, path):
        node = self._document
        for key in path:
            if isinstance(node, dict) and isinstance(key, str) and key in node:
                node = node[key]
            elif isinstance(node, list) and isinstance(key, int) and -len(node) <= key < len(node):
                node = node[key]
            else:
                return _Unset(path)
        return node

    def _wrap(self, path):
        """A field's value; a section (object, array) or a field not set as a _Node, through
        which it can be set (scene.eyelids.closedness = 0.2 creates the eyelids section). A
        name the scene format does not have is an AttributeError (a misspelt read is not
        taken for a default)."""
        value = self._get(path)
        if isinstance(value, _Unset):
            if isinstance(path[-1], str) and self._unknown(path):
                raise AttributeError(f"{_where(path)}: not a field of the scene format (docs/scene-format.md)")
            return _Node(self, path)
        if isinstance(value, (dict, list)):
            return _Node(self, path)
        return value

    def _unknown(self, path):
        """Whether the parser calls the field at `path` (not set) an unknown key."""
        trial = copy.deepcopy(self._document)
        node = trial
        for key in path[:-1]:
            if isinstance(node, list):
                return False  # an index beyond an array: not a name
            node = node.setdefault(key, {})
            if not isinstance(node, (dict, list)):
                return False
        if not isinstance(node, dict):
            return False
        node[path[-1]] = None
        try:
            _eyeray.check(json.dumps(trial), self._base_directory)
        except SceneError as e:
            return any(m.startswith(f"{_where(path)}: unknown key") for m in e.args[0])
        return False

    def _checked(self, before):
        """Checks the document (unless a changes() block defers it); refused, restores it."""
        if self._deferred:
            return
        try:
            _eyeray.check(json.dumps(self._document), self._base_directory)
        except BaseException:
            object.__setattr__(self, "_document", before)
            raise

    def _set(self, path, value):
        value = _plain(value, path)
        before = copy.deepcopy(self._document)
        try:
            node = self._document
            for key in path[:-1]:
                if isinstance(node, list):
                    if not isinstance(key, int) or not -len(node) <= key < len(node):
                        raise SceneError([f"{_where(path)}: index {key} is beyond the array's {len(node)} elements"])
                    node = node[key]
                else:
                    if key not in node or not isinstance(node[key], (dict, list)):
                        node[key] = {}
                    node = node[key]
            last = path[-1]
            if isinstance(node, list):
                if not isinstance(last, int) or not -len(node) <= last < len(node):
                    raise SceneError([f"{_where(path)}: index {last} is beyond the array's {len(node)} elements"])
            node[last] = value
        except BaseException:
            object.__setattr__(self, "_document", before)
            raise
        self._checked(before)

    def _delete(self, path):
        before = copy.deepcopy(self._document)
        parent = self._get(path[:-1]) if len(path) > 1 else self._document
        if isinstance(parent, dict) and path[-1] in parent:
            del parent[path[-1]]
        elif isinstance(parent, list) and isinstance(path[-1], int) and -len(parent) <= path[-1] < len(parent):
            del parent[path[-1]]
        else:
            raise AttributeError(f"{_where(path)}: not set")
        self._checked(before)


class _Changes:
    """with scene.changes(): ... -- assignments checked together at the end."""

    def __init__(self, scene):
        self._scene = scene

    def __enter__(self):
        object.__setattr__(self._scene, "_deferred", self._scene._deferred + 1)
        self._before = copy.deepcopy(self._scene._document)
        return self._scene

    def __exit__(self, kind, error, trace):
        object.__setattr__(self._scene, "_deferred", self._scene._deferred - 1)
        if kind is not None:
            object.__setattr__(self._scene, "_document", self._before)
            return False
        self._scene._checked(self._before)
        return False
