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

__all__ = ["Scene", "RenderResult", "SceneError", "version", "read_exr", "read_png"]

version = _eyeray.version
read_exr = _eyeray.read_exr
read_png = _eyeray.read_png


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

    def __bool__(self):
        return False

    def __eq__(self, other):
        return isinstance(other, _Unset) and other._path == self._path

    def __repr__(self):
        return f"<eyeray field {'.'.join(map(str, self._path))}: not set, its default applies>"


class _Node:
    """A section of the scene (an object or an array), reached by attributes or indices."""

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
        return self._scene._wrap(self._path + [key])

    def __setitem__(self, key, value):
        self._scene._set(self._path + [key], value)

    def __len__(self):
        value = self._value()
        return len(value) if isinstance(value, (list, dict)) else 0

    def append(self, value):
        """Appends to an array section (e.g. scene.leds.append({...}))."""
        current = self._value()
        items = list(current) if isinstance(current, list) else []
        self._scene._set(self._path, items + [copy.deepcopy(value)])

    def to_dict(self):
        value = self._value()
        return None if isinstance(value, _Unset) else copy.deepcopy(value)

    def is_set(self):
        return not isinstance(self._value(), _Unset)

    def __bool__(self):
        return self.is_set()

    def __eq__(self, other):
        mine = self.to_dict()
        return mine == (other.to_dict() if isinstance(other, _Node) else other)

    def __repr__(self):
        where = ".".join(map(str, self._path))
        if not self.is_set():
            return f"<eyeray field {where}: not set, its default applies>"
        return f"<eyeray section {where}: {json.dumps(self._value())}>"


class _CallableNode(_Node):
    """A section that is also an action of the scene (render, truth)."""

    def __init__(self, scene, path, action):
        super().__init__(scene, path)
        object.__setattr__(self, "_action", action)

    def __call__(self, *args, **kwargs):
        return self._action(*args, **kwargs)


class Scene:
    """A scene: its fields as attributes (scene.eye.pupil_radius_mm), checked as they are set."""

    def __init__(self, document=None, base_directory="."):
        object.__setattr__(self, "_document", {} if document is None else copy.deepcopy(document))
        object.__setattr__(self, "_base_directory", str(base_directory))
        self.validate()

    # -- files ----------------------------------------------------------------------------
    @classmethod
    def load(cls, path):
        """Reads a scene file; relative file names in it are relative to its directory."""
        with open(path) as f:
            document = json.load(f)
        return cls(document, os.path.dirname(os.path.abspath(path)))

    @classmethod
    def from_dict(cls, document, base_directory="."):
        return cls(document, base_directory)

    def to_dict(self):
        return copy.deepcopy(self._document)

    def to_json(self):
        return json.dumps(self._document, indent=2)

    def save(self, path):
        """Writes the scene file (under a temporary name, then renamed: never half written)."""
        directory = os.path.dirname(os.path.abspath(path))
        handle, temporary = tempfile.mkstemp(dir=directory, prefix="." + os.path.basename(path) + ".tmp.")
        try:
            with os.fdopen(handle, "w") as f:
                f.write(self.to_json() + "\n")
            os.replace(temporary, path)
        except BaseException:
            if os.path.exists(temporary):
                os.remove(temporary)
            raise

    # -- the work ---------------------------------------------------------------------------
    def validate(self):
        """Checks the scene as `eyeray validate` does; SceneError lists every problem."""
        _eyeray.validate(json.dumps(self._document), self._base_directory)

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
            document.setdefault("render", {})["samples_per_pixel"] = samples_per_pixel
        if seed is not None:
            document.setdefault("render", {})["seed"] = seed
        return RenderResult(_eyeray.render(json.dumps(document), self._base_directory, threads))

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
        which it can be set (scene.eyelids.closedness = 0.2 creates the eyelids section)."""
        value = self._get(path)
        if isinstance(value, (dict, list, _Unset)):
            return _Node(self, path)
        return value

    def _set(self, path, value):
        if isinstance(value, _Node):
            value = value.to_dict()
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if isinstance(value, np.generic):
            value = value.item()
        if isinstance(value, tuple):
            value = list(value)
        before = copy.deepcopy(self._document)
        node = self._document
        for key in path[:-1]:
            if isinstance(node, list):
                if not isinstance(key, int) or not -len(node) <= key < len(node):
                    raise SceneError([f"{'.'.join(map(str, path))}: index {key} is beyond the array's {len(node)} elements"])
                node = node[key]
            else:
                if key not in node or not isinstance(node[key], (dict, list)):
                    node[key] = {}
                node = node[key]
        last = path[-1]
        if isinstance(node, list):
            if not isinstance(last, int) or not -len(node) <= last < len(node):
                raise SceneError([f"{'.'.join(map(str, path))}: index {last} is beyond the array's {len(node)} elements"])
            node[last] = copy.deepcopy(value)
        else:
            node[last] = copy.deepcopy(value)
        try:
            self.validate()
        except SceneError:
            object.__setattr__(self, "_document", before)
            raise

    def _delete(self, path):
        before = copy.deepcopy(self._document)
        parent = self._get(path[:-1]) if len(path) > 1 else self._document
        if isinstance(parent, dict) and path[-1] in parent:
            del parent[path[-1]]
        elif isinstance(parent, list) and isinstance(path[-1], int):
            del parent[path[-1]]
        else:
            raise AttributeError(".".join(map(str, path)))
        try:
            self.validate()
        except SceneError:
            object.__setattr__(self, "_document", before)
            raise
