"""RulService: tool models are reused while a file is unchanged and rebuilt when it changes."""

from lifespan_fea.bench import sliding_history
from lifespan_fea.service import FeaServiceConfig, RulService
from lifespan_tools.tool import TOOLS_DIR
import pytest


def test_models_follow_the_file_content(tmp_path):
    service = RulService(FeaServiceConfig(cache_dir=str(tmp_path / 'cache')))
    path = tmp_path / 'mine.yaml'
    text = (TOOLS_DIR / 'tool4.yaml').read_text()
    path.write_text(text)
    first = service.model_for(str(path))
    assert service.model_for(str(path)) is first
    path.write_text(text.replace('thickness: 0.005', 'thickness: 0.004', 1))
    edited = service.model_for(str(path))
    assert edited is not first
    assert edited.tool.content_hash != first.tool.content_hash


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match='mesh_size_m'):
        FeaServiceConfig(mesh_size_m=0.0)
    with pytest.raises(ValueError, match='rul_cap'):
        FeaServiceConfig(rul_cap=float('inf'))


def test_reply_is_finite_and_capped(tmp_path):
    service = RulService(FeaServiceConfig(cache_dir=str(tmp_path / 'cache'), rul_cap=50.0))
    reply = service.estimate('tool1', sliding_history(60, 0.6), full_map=False)
    assert reply.success and reply.rul == 50.0 and reply.element_damage == []
