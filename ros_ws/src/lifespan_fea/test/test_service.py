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


def test_the_warm_up_prepares_the_default_tool_first(monkeypatch, tmp_path):
    """A request for the default tool must not wait while the other built-ins are prepared."""
    from lifespan_tools.tool import builtin_tool_ids
    service = RulService(FeaServiceConfig(tool='tool3', cache_dir=str(tmp_path)))
    order = []
    monkeypatch.setattr(service, 'model_for', order.append)
    assert service.precompute_builtin() == order
    others = [t for t in builtin_tool_ids() if t != 'tool3']
    assert order == ['tool3'] + others and len(others) == len(builtin_tool_ids()) - 1
