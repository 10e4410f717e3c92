from sb3_hopper.callbacks.auc_eval import AUCEvalCallback, curve_auc

__all__ = ["AUCEvalCallback", "curve_auc"]
