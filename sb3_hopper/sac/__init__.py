from sb3_hopper.sac.preset import BACKENDS, FIXED_ALPHA, JAX_INSTALL, saved_backend
from sb3_hopper.sac.sac import ReportSAC

__all__ = ["BACKENDS", "FIXED_ALPHA", "JAX_INSTALL", "ReportSAC", "sac_class", "saved_backend"]


def sac_class(backend: str = "sb3") -> type:
    """
    The report's SAC on an engine: ``"sb3"`` (``ReportSAC``, SB3's SAC in PyTorch, the default) or
    ``"sbx"`` (``ReportSBXSAC``, SBX's SAC in JAX; needs ``pip install "sb3-hopper[jax]"``).

    :param backend: the engine
    :return: the class, with the same constructor arguments on both engines
    """
    if backend == "sb3":
        return ReportSAC
    if backend == "sbx":
        from sb3_hopper.sac.sbx_sac import ReportSBXSAC

        return ReportSBXSAC
    raise ValueError(f"backend={backend!r} is invalid: accepted values are {tuple(BACKENDS)}")
