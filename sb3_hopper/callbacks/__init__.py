from sb3_hopper.callbacks.auc_eval import EVAL_ENVS, AUCEvalCallback, curve_auc

__all__ = ["EVAL_ENVS", "AUCEvalCallback", "curve_auc"]
