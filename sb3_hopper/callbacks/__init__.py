from sb3_hopper.callbacks.auc_eval import EVAL_ENVS, REPORT_AUC_SCALE, AUCEvalCallback, curve_auc, report_auc
from sb3_hopper.callbacks.diagnostics import PolicyDiagnosticsCallback

__all__ = ["EVAL_ENVS", "REPORT_AUC_SCALE", "AUCEvalCallback", "PolicyDiagnosticsCallback", "curve_auc", "report_auc"]
