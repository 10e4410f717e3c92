from sb3_hopper.callbacks.auc_eval import EVAL_ENVS, AUCEvalCallback, curve_auc
from sb3_hopper.callbacks.diagnostics import PolicyDiagnosticsCallback

__all__ = ["EVAL_ENVS", "AUCEvalCallback", "PolicyDiagnosticsCallback", "curve_auc"]
