__version__: str

def project(
    point: tuple[float, float, float] | list[float],
    *,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    width: int = 640,
    height: int = 480,
) -> tuple[float, float]: ...
def unproject(
    pixel: tuple[float, float],
    depth_m: float,
    *,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    width: int = 640,
    height: int = 480,
) -> tuple[float, float, float]: ...
