"""What a new study can be (GET /spaces): the controller spaces, the named speed profiles, and every choice of the
study form with its line of help and its default, each read from its registry."""

from __future__ import annotations

from dogbo_sim.profiles import NAMED_PROFILES
from dogbo_sim.spaces import SPACES, ParameterSpace
from pydantic import BaseModel, Field

from dogbo.proposers.kernels import KERNELS
from dogbo.studies.schemas import CHOICE_HELP, StudyCreate


class Suggested(BaseModel):
    """What a new study on the space starts from (the paper's set-up for it)."""

    profile: str
    seconds: float
    grid_seconds: float


class SpaceInfo(BaseModel):
    names: list[str]
    units: list[str] = Field(description='each parameter\'s unit; "" for a pure number')
    descriptions: list[str] = Field(description="what each parameter does")
    lower: list[float]
    upper: list[float]
    defaults: list[float] = Field(description="the hand-tuned controller")
    controller: str
    suggested: Suggested


class Meta(BaseModel):
    spaces: dict[str, SpaceInfo]
    profiles: dict[str, str] = Field(description="named speed profiles and what each is")
    kernels: list[str] = Field(description="the kernels, the default first")
    choices: dict[str, dict[str, str]] = Field(description="for kernel, acquisition, hyper_policy and cost_kind: "
                                                           "each option and its line of help")
    defaults: dict[str, str] = Field(description="the option a new study takes of each choice")


def space_info(sp: ParameterSpace) -> SpaceInfo:
    return SpaceInfo(names=sp.names, units=sp.units, descriptions=[p.description for p in sp.parameters],
                     lower=list(sp.lower), upper=list(sp.upper), defaults=sp.defaults, controller=sp.controller,
                     suggested=Suggested(profile=sp.suggested.profile, seconds=sp.suggested.seconds,
                                         grid_seconds=sp.suggested.grid_seconds))


def meta() -> Meta:
    return Meta(spaces={name: space_info(sp) for name, sp in SPACES.items()}, profiles=NAMED_PROFILES,
                kernels=list(KERNELS), choices=CHOICE_HELP,
                defaults={kind: StudyCreate.model_fields[kind].default for kind in CHOICE_HELP})
