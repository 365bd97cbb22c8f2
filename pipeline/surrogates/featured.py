"""A metamodel fitted on a problem's features of the designs (:class:`pipeline.problem.Features`).

When the full model depends on a design only through fewer quantities than
its variables (the ISU's orifices only through their total area, MODEL.md
Eq. 31), a metamodel of the variables has to learn that invariance from the
sample, and a sample spread over every level of n sees each physical design
on one level only. :class:`OnFeatures` gives its metamodel the features
instead: it maps the designs the stages hand it (natural units, the design
space's columns) to the features and passes them on, so the stages, the
optimizer and the stored artifacts keep working in the design variables.
"""
from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator

#: The metamodel methods whose first argument is designs (mapped to the features before the call).
_DESIGN_METHODS = ("predict", "predict_std", "predict_mean_std", "predict_proba_regime", "predict_with_regime",
                   "predict_conditions", "regime_predictions")


class OnFeatures(BaseEstimator):
    """``model`` (a metamodel whose bounds are the features') on ``features(X)`` of the designs X.

    Every other attribute (``info``, ``fit_time_s``, ``n_train``,
    ``hyperparameters``, ``describe``, ...) is the model's.
    """

    def __init__(self, model, features):
        self.model = model
        self.features = features

    @property
    def name(self):
        return self.model.name

    def fit(self, X, y, **kwargs):
        self.model.fit(self.features(X), y, **kwargs)
        return self

    def refit(self, X, y, hyperparameters="warm", **kwargs):
        """A new :class:`OnFeatures` of the model's refit (:meth:`pipeline.surrogates.base.Surrogate.refit`)."""
        return OnFeatures(self.model.refit(self.features(X), y, hyperparameters=hyperparameters, **kwargs),
                          self.features)

    def __getattr__(self, name):
        if name.startswith("__") or name in ("model", "features"):
            raise AttributeError(name)  # unpickling and copies look these up before __init__ ran
        attr = getattr(self.model, name)
        if name in _DESIGN_METHODS:
            features = self.features

            def on_features(X, *args, **kwargs):
                return attr(features(np.atleast_2d(np.asarray(X, dtype=float))), *args, **kwargs)

            return on_features
        return attr

    def __repr__(self, N_CHAR_MAX=700):
        return f"OnFeatures({self.model!r}, features={tuple(self.features.names)})"
