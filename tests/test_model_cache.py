"""load_model checks a file once while it is unchanged, and again when it changes."""

import os
import shutil

import pytest

import avabsorber as av
from avabsorber.vehicle import contract


def test_a_shipped_model_is_checked_once_and_returned_again():
    first = av.load_model("absorber")
    assert av.load_model("absorber") is first


def test_a_user_file_is_imported_once_and_again_when_it_changes(tmp_path):
    import avabsorber.generated

    source = os.path.join(os.path.dirname(avabsorber.generated.__file__), "conventional.py")
    path = tmp_path / "conventional.py"
    shutil.copyfile(source, path)
    first = av.load_model(path)
    assert av.load_model(path) is first and av.load_model(str(path)) is first
    # A hand edit after loading: the next load checks the file again and refuses it.
    text = path.read_text()
    path.write_text(text.replace('"""', '"""Edited. ', 1))
    with pytest.raises(contract.ContractError, match="content"):
        av.load_model(path)
    # Restored: checked and imported anew (a new module object).
    path.write_text(text)
    again = av.load_model(path)
    assert again is not first and again.module is not first.module
    assert again.parameters == first.parameters
