"""The generated reference pages name every key of every schema, every output variable and
every preset: keys are found here by walking the pydantic models themselves, independently of
the JSON schema the pages are generated from."""

import typing

import pydantic
import pytest

from pantosim import presets
from pantosim.case import OUTPUT_VARIABLES, Case
from pantosim.catenary import TYPES
from pantosim.reference import case_file_page, output_page, presets_page, split_unit
from pantosim.study.spec import StudySpec


def models_in(annotation) -> list[type[pydantic.BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, pydantic.BaseModel):
        return [annotation]
    return [model for arg in typing.get_args(annotation) for model in models_in(arg)]


def dotted_keys(model: type[pydantic.BaseModel], prefix: str = "") -> list[tuple[str, pydantic.fields.FieldInfo]]:
    found = []
    for name, field in model.model_fields.items():
        found.append((prefix + name, field))
        for inner in models_in(field.annotation):
            found += dotted_keys(inner, f"{prefix}{name}.")
    return found


def case_keys():
    keys = [(key, field) for key, field in dotted_keys(Case) if not key.startswith("catenary.")]
    for kind in TYPES.values():
        keys += dotted_keys(kind.schema, "catenary.")
    return keys


def test_every_case_and_study_key_is_in_the_reference():
    page = case_file_page()
    keys = [key for key, _ in case_keys()] + [key for key, _ in dotted_keys(StudySpec)]
    assert len(keys) > 150
    missing = [key for key in keys if f"`{key}`" not in page]
    assert not missing


@pytest.mark.parametrize("key, field", case_keys() + dotted_keys(StudySpec),
                         ids=lambda v: v if isinstance(v, str) else "")
def test_every_key_says_what_it_is(key, field):
    unit, text = split_unit(field.description or "")
    assert len(text) > 10, f"{key} has no docstring of its own"


def test_units_are_stated_where_the_schema_says_them():
    page = case_file_page()
    assert "`run.dt` · *float* · s · default `0.0001` · > 0" in page
    assert "`catenary.bending_stiffness` · *float* · N·m²" in page


def test_every_output_variable_and_preset_is_in_the_reference():
    outputs, sets = output_page(), presets_page()
    assert all(f"`{name}`" in outputs for name in OUTPUT_VARIABLES)
    for kind in presets.KINDS:
        for name in presets.names(kind):
            citation = " ".join(presets.get(kind, name)["citation"].split())
            assert f"### `{name}`" in sets and citation in sets
