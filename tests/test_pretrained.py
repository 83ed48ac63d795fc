"""ImageNet backbone weights from a local file: torchvision's ResNet-18 layout into GANet-small,
the ERFNet authors' encoder layout into ERFNet; mismatches and wrong files refused by name."""

import pytest
import torch

from hdlane.core.errors import InputError
from hdlane.detector import build_detector, training_config
from hdlane.detector.pretrained import load_pretrained


def _bn(prefix, c):
    return {f"{prefix}.weight": torch.rand(c), f"{prefix}.bias": torch.rand(c), f"{prefix}.running_mean": torch.rand(c),
            f"{prefix}.running_var": torch.rand(c) + 0.5, f"{prefix}.num_batches_tracked": torch.tensor(7)}


def torchvision_resnet18_layout():
    """A state dict with torchvision.models.resnet18's key names and shapes (random values)."""
    state = {"conv1.weight": torch.randn(64, 3, 7, 7), **_bn("bn1", 64)}
    cin = 64
    for layer, cout in enumerate((64, 128, 256, 512), 1):
        for block in (0, 1):
            p = f"layer{layer}.{block}"
            first = cin if block == 0 else cout
            state[f"{p}.conv1.weight"] = torch.randn(cout, first, 3, 3)
            state.update(_bn(f"{p}.bn1", cout))
            state[f"{p}.conv2.weight"] = torch.randn(cout, cout, 3, 3)
            state.update(_bn(f"{p}.bn2", cout))
            if block == 0 and layer > 1:
                state[f"{p}.downsample.0.weight"] = torch.randn(cout, cin, 1, 1)
                state.update(_bn(f"{p}.downsample.1", cout))
        cin = cout
    state["fc.weight"], state["fc.bias"] = torch.randn(1000, 512), torch.randn(1000)
    return state


def erfnet_authors_layout():
    """The ERFNet authors' ImageNet encoder checkpoint layout (DataParallel prefix, Features wrapper)."""
    enc = "module.features.encoder"
    state = {}

    def down(p, cin, cout):
        state[f"{p}.conv.weight"], state[f"{p}.conv.bias"] = torch.randn(cout - cin, cin, 3, 3), torch.randn(cout - cin)
        state.update({k: v for k, v in _bn(f"{p}.bn", cout).items()})

    def block(p, c):
        for name, shape in (("conv3x1_1", (3, 1)), ("conv1x3_1", (1, 3)), ("conv3x1_2", (3, 1)), ("conv1x3_2", (1, 3))):
            state[f"{p}.{name}.weight"], state[f"{p}.{name}.bias"] = torch.randn(c, c, *shape), torch.randn(c)
        state.update(_bn(f"{p}.bn1", c))
        state.update(_bn(f"{p}.bn2", c))

    down(f"{enc}.initial_block", 3, 16)
    down(f"{enc}.layers.0", 16, 64)
    for i in range(1, 6):
        block(f"{enc}.layers.{i}", 64)
    down(f"{enc}.layers.6", 64, 128)
    for i in range(7, 15):
        block(f"{enc}.layers.{i}", 128)
    state["module.classifier.linear.weight"] = torch.randn(1000, 128)
    return {"epoch": 90, "state_dict": state}


def test_torchvision_resnet18_weights_set_every_backbone_weight_of_ganet_small(tmp_path):
    state = torchvision_resnet18_layout()
    torch.save(state, tmp_path / "resnet18.pth")
    net = build_detector("ganet_small", input_height=64, input_width=192, width=1.0)
    report = load_pretrained(net, "ganet_small", tmp_path / "resnet18.pth")
    assert report["missing"] == [] and sorted(report["unexpected"]) == ["fc.bias", "fc.weight"]
    ours = net.state_dict()
    backbone = [k for k in ours if k.startswith("backbone.")]
    assert report["loaded"] == len(backbone) == len(state) - 2
    assert torch.equal(ours["backbone.stem.0.weight"], state["conv1.weight"])
    assert torch.equal(ours["backbone.stages.2.0.shortcut.0.weight"], state["layer3.0.downsample.0.weight"])
    assert torch.equal(ours["backbone.stages.3.1.bn2.running_var"], state["layer4.1.bn2.running_var"])


def test_the_erfnet_authors_encoder_sets_every_encoder_weight(tmp_path):
    checkpoint = erfnet_authors_layout()
    torch.save(checkpoint, tmp_path / "erfnet_encoder_pretrained.pth.tar")
    net = build_detector("erfnet", input_height=64, input_width=192, width=1.0)
    report = load_pretrained(net, "erfnet", tmp_path / "erfnet_encoder_pretrained.pth.tar")
    encoder = [k for k in net.state_dict() if k.startswith("encoder.")]
    assert report["missing"] == [] and report["unexpected"] == ["module.classifier.linear.weight"]
    assert report["loaded"] == len(encoder)
    state = checkpoint["state_dict"]
    assert torch.equal(net.state_dict()["encoder.0.conv.weight"], state["module.features.encoder.initial_block.conv.weight"])
    assert torch.equal(net.state_dict()["encoder.9.c13b.weight"], state["module.features.encoder.layers.8.conv1x3_2.weight"])


def test_a_shape_mismatch_or_a_foreign_file_is_refused_by_name(tmp_path):
    torch.save(torchvision_resnet18_layout(), tmp_path / "resnet18.pth")
    narrow = build_detector("ganet_small", input_height=64, input_width=192, width=0.25)
    before = {k: v.clone() for k, v in narrow.state_dict().items()}
    with pytest.raises(InputError, match=r"resnet18\.pth: weight 'conv1\.weight' has shape \(64, 3, 7, 7\)"):
        load_pretrained(narrow, "ganet_small", tmp_path / "resnet18.pth")
    assert all(torch.equal(before[k], v) for k, v in narrow.state_dict().items())  # nothing half-loaded
    erfnet = build_detector("erfnet", input_height=64, input_width=192, width=1.0)
    with pytest.raises(InputError, match=r"resnet18\.pth: none of its .* keys maps onto the erfnet backbone"):
        load_pretrained(erfnet, "erfnet", tmp_path / "resnet18.pth")
    (tmp_path / "junk.pth").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match=r"junk\.pth: not a readable PyTorch weights file"):
        load_pretrained(erfnet, "erfnet", tmp_path / "junk.pth")


def test_a_run_takes_only_its_own_detectors_file():
    from hdlane.config import validate_config

    detector = validate_config({"detector": {"pretrained": {"ganet_small": "weights/resnet18.pth"}}})["detector"]
    assert training_config(detector, "ganet_small")["pretrained"] == {"ganet_small": "weights/resnet18.pth"}
    assert "pretrained" not in training_config(detector, "erfnet")  # an erfnet run's config is unchanged


def test_training_starts_from_the_file_records_it_and_new_bytes_under_the_same_name_train_afresh(tmp_path, capsys):
    from test_ganet import GANET_CFG, GANET_POST, _road_set

    from hdlane.detector.train import train_detector

    manifest, val = _road_set(tmp_path / "set", n=6)
    torch.manual_seed(0)
    torch.save(torchvision_resnet18_layout(), tmp_path / "resnet18.pth")
    cfg = {**GANET_CFG, "width": 1.0, "steps": 2, "pretrained": {"ganet_small": str(tmp_path / "resnet18.pth")}}
    summary = train_detector(manifest, cfg, 0, tmp_path / "g.pt", tmp_path / "ck", val, GANET_POST, 0.0)
    assert summary["pretrained"]["loaded"] == 120 and summary["pretrained"]["missing"] == []
    assert "backbone from" in capsys.readouterr().out
    torch.manual_seed(1)  # other weights, the same file name: a rerun must not resume the old run
    torch.save(torchvision_resnet18_layout(), tmp_path / "resnet18.pth")
    train_detector(manifest, cfg, 0, tmp_path / "g2.pt", tmp_path / "ck", val, GANET_POST, 0.0)
    out = capsys.readouterr().out
    assert "resuming from" not in out and "made with other training data" in out
