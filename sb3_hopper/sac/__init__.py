from sb3_hopper.sac.sac import FIXED_ALPHA, ReportSAC

__all__ = ["FIXED_ALPHA", "ReportSAC"]
