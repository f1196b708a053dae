"""The study model's diagnostics as the API answers them (``GET /studies/{id}/model``)."""

from __future__ import annotations

from pydantic import BaseModel, Field


class ParameterImportance(BaseModel):
    parameter: str
    index: int = Field(description="the parameter's position in the space")
    first_order: float = Field(description="share of the variance of the predicted mean over the grid's candidates "
                               "explained by this parameter alone (0..1)")
    lengthscale: float | None = Field(None, description="the kernel's length scale of this parameter (normalized "
                                      "by the safe box) where the kernel has one: se and dog_cost; null for the "
                                      "DoG kernels, which compare simulated phi, not parameters")


class ParameterSlice(BaseModel):
    """The grid's candidates binned by one parameter (equal bins over the safe box)."""

    parameter: str
    index: int
    edges: list[float] = Field(description="bin edges, bins + 1 values")
    count: list[int] = Field(description="candidates in each bin")
    mean: list[float | None] = Field(description="average predicted cost of the bin's candidates; null: empty bin")
    lower: list[float | None] = Field(description="mean less their average posterior standard deviation")
    upper: list[float | None] = Field(description="mean plus their average posterior standard deviation")
    best: list[float | None] = Field(description="lowest predicted cost in the bin")


class ModelMap(BaseModel):
    """The grid's candidates binned over two parameters: rows along y, columns along x."""

    x: str
    y: str
    x_index: int
    y_index: int
    x_edges: list[float]
    y_edges: list[float]
    count: list[list[int]] = Field(description="candidates per cell, [y bin][x bin]")
    mean: list[list[float | None]] = Field(description="average predicted cost per cell; null: no grid point there")
    best: list[list[float | None]] = Field(description="lowest predicted cost per cell")


class TrialCheck(BaseModel):
    """A scored trial: what it cost, and what the model predicts for it without it (leave-one-out)."""

    trial_id: int
    number: int
    status: str
    params: list[float]
    cost: float
    fell: bool
    loo_mean: float = Field(description="the cost predicted by the model fitted to the other trials")
    loo_lower: float
    loo_upper: float = Field(description="loo_mean -/+ one predictive standard deviation (noise included)")


class LooSummary(BaseModel):
    rmse: float = Field(description="root mean square of observed - loo_mean, cost units")
    spearman: float | None = Field(description="rank correlation of loo_mean with the observed cost (3+ trials)")
    trustworthy: bool = Field(description="the model ranks the trials it has not seen as the robot did: at least "
                              "5 scored trials and a rank correlation of at least 0.5")
    verdict: str = Field(description="that, in one line for the operator")


class PointsUsed(BaseModel):
    candidates: int = Field(description="grid rows inside the safe box that no trial holds")
    used: int = Field(description="rows the plots are computed from")
    subsampled: bool = Field(description="true when over the limit: a seeded random subset (the study's seed)")


class StudyModel(BaseModel):
    study_id: int
    kernel: str
    scale: str = Field(description="what the GP models: 'cost' or 'log(1 + cost)' (then bands are asymmetric)")
    observations: int
    fitted: bool = Field(description="hyperparameters fitted by marginal likelihood (else the defaults: "
                         "hyper_policy gated before the costs span hyper_threshold, or fixed)")
    fit_error: str | None = None
    hypers: dict = Field(description="length scales (one per feature), outputscale, noise, constant mean")
    feature_names: list[str] = Field(description="what each length scale is a length scale of")
    parameters: list[str]
    points: PointsUsed
    importance: list[ParameterImportance] = Field(description="most important first")
    interactions: float = Field(description="1 - the sum of the first-order shares: the variance left to "
                                "interactions between parameters (and binning noise)")
    slices: list[ParameterSlice] = Field(description="one per parameter, in the space's order")
    contour: ModelMap
    trials: list[TrialCheck]
    loo: LooSummary
    cost_bounds: tuple[float, float] = Field(description="every predicted cost here is clamped to what a cost can "
                                             "be: 0 up to 100 (a fall at the start)")
    clamped: int = Field(description="how many of the grid points' predicted means were outside cost_bounds "
                         "(extrapolations far from the trials)")
