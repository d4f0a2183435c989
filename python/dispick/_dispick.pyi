"""Type stubs of the native module ``dispick._dispick`` (re-exported by ``dispick``)."""

import os
from types import ModuleType
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

ColorArray = npt.NDArray[np.uint8]
"""uint8, shape (H, W, 3), RGB."""
DepthArray = Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]
"""float32 (or float64), shape (H, W), metres; NaN or 0 = missing."""
Intrinsics = Union[npt.ArrayLike, Mapping[str, float]]
"""A 3x3 matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] or a dict of fx, fy, cx, cy."""
Config = Union[None, Mapping[str, Mapping[str, Any]], str, "os.PathLike[str]"]
"""None, a dict of tables, or the path of a TOML file."""

class ImplausibleFrameError(ValueError):
    """A frame no camera would give (random depth, almost no valid depth, a wrong depth scale
    or focal length, no visible support)."""

class Grasp:
    """A top-down parallel-jaw grasp in the image and the camera frame."""

    @property
    def center_px(self) -> Tuple[float, float]: ...
    @property
    def angle_rad(self) -> float: ...
    @property
    def opening_px(self) -> float: ...
    @property
    def opening_m(self) -> float: ...
    @property
    def width_px(self) -> float: ...
    @property
    def depth_m(self) -> float: ...
    @property
    def point_camera_m(self) -> Tuple[float, float, float]: ...
    @property
    def gdi(self) -> float: ...
    @property
    def gdi_plus(self) -> float: ...
    @property
    def score(self) -> float: ...
    @property
    def cluster(self) -> int: ...
    @property
    def grasp_depth_m(self) -> Optional[float]: ...
    @property
    def second_object_share(self) -> Optional[float]: ...
    @property
    def fits_sides(self) -> Optional[bool]: ...
    def to_dict(self) -> Dict[str, Any]:
        """The grasp as ``dispick plan --json`` prints it."""

class Push:
    """A push from a cluttered point toward the freest point of the workspace."""

    @property
    def start_px(self) -> Tuple[float, float]: ...
    @property
    def end_px(self) -> Tuple[float, float]: ...
    @property
    def freest_px(self) -> Tuple[float, float]: ...
    @property
    def from_px(self) -> Tuple[float, float]: ...
    @property
    def start_camera_m(self) -> Tuple[float, float, float]: ...
    @property
    def end_camera_m(self) -> Tuple[float, float, float]: ...
    @property
    def safe(self) -> bool: ...
    @property
    def push_height_m(self) -> float: ...
    @property
    def length_m(self) -> float: ...
    def to_dict(self) -> Dict[str, Any]:
        """The push as ``dispick plan --json`` prints it."""

class Decision:
    """One decision; ``to_dict()`` is the document of ``dispick plan --json`` (``load_ms`` 0)."""

    @property
    def kind(self) -> str:
        """``"grasp"``, ``"push"`` or ``"done"``."""
    @property
    def reason(self) -> str: ...
    @property
    def grasp(self) -> Optional[Grasp]: ...
    @property
    def push(self) -> Optional[Push]: ...
    @property
    def clutter(self) -> Dict[str, Any]:
        """``{"global": float | None, "local": [float, ...]}``."""
    @property
    def timing_ms(self) -> Dict[str, float]: ...
    @property
    def candidates(self) -> List[Dict[str, Any]]: ...
    @property
    def robot(self) -> Optional[Dict[str, Any]]: ...
    @property
    def warnings(self) -> List[Dict[str, Any]]: ...
    def to_dict(self) -> Dict[str, Any]: ...

class Picker:
    """The Disperse+Grasp decision maker (or another of the paper's variants)."""

    def __init__(self, variant: str = "disperse-grasp", seed: int = 0, config: Config = None) -> None: ...
    @property
    def variant(self) -> str: ...
    @property
    def seed(self) -> int: ...
    def decide(
        self,
        color: ColorArray,
        depth: DepthArray,
        K: Intrinsics,
        background: Union[str, float, DepthArray, None] = "plane",
        workspace: Union[str, Tuple[int, int, int, int], None] = "auto",
        hand_eye: Union[None, str, "os.PathLike[str]", Mapping[str, Any]] = None,
    ) -> Decision:
        """Decide grasp, push or done on one RGB-D frame (releases the GIL)."""
    def report(self, outcome: Union[bool, Mapping[str, Any]]) -> None:
        """Feed back the outcome of the last grasp or push."""
    def reset(self) -> None:
        """Forget the reported outcomes (a new heap)."""

class Simulation:
    """A deterministic cluttered tabletop with a top-down RGB-D camera and a gripper."""

    def __init__(
        self,
        config: Config = None,
        objects: Union[None, int, Sequence[str]] = None,
    ) -> None: ...
    @property
    def config(self) -> Dict[str, Any]: ...
    @staticmethod
    def object_kinds() -> List[str]: ...
    def new_heap(self, seed: int, index: int) -> Dict[str, Any]: ...
    def observe(self) -> Tuple[ColorArray, npt.NDArray[np.float32], npt.NDArray[np.float64]]: ...
    def background(self) -> Optional[npt.NDArray[np.float32]]: ...
    def workspace(self) -> Optional[Tuple[int, int, int, int]]: ...
    def objects_left(self) -> int: ...
    def grasp(self, action: Union[Decision, Grasp]) -> Dict[str, Any]: ...
    def push(self, action: Union[Decision, Push]) -> Dict[str, Any]: ...

def clutter_map(color: ColorArray) -> Tuple[float, npt.NDArray[np.float32]]:
    """Feature Congestion clutter: the mean score and the float32 H x W map."""

def load_frame(
    folder: Union[str, "os.PathLike[str]"], depth_scale: Optional[float] = None
) -> Tuple[ColorArray, npt.NDArray[np.float32], npt.NDArray[np.float64]]:
    """A saved frame folder (color.png, depth.npy or depth.png, camera.json) as arrays."""

def variants() -> List[str]:
    """The policy variant names."""

robot: ModuleType
