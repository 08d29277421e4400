import torch

from torch_data.models import GGCNN, count_parameters


def test_ggcnn_has_reference_parameter_count():
    assert count_parameters(GGCNN()) == 62420


def test_ggcnn_output_matches_input_size():
    model = GGCNN()
    for size in (300, 96):
        outputs = model(torch.zeros(2, 1, size, size))
        assert len(outputs) == 4
        assert all(o.shape == (2, 1, size, size) for o in outputs)


def test_ggcnn_loss_is_sum_of_four_mse_terms():
    torch.manual_seed(0)
    model = GGCNN()
    x = torch.randn(2, 1, 96, 96)
    targets = tuple(torch.rand(2, 1, 96, 96) for _ in range(4))
    loss, parts, preds = model.compute_loss(x, targets)
    expected = sum(((p - t) ** 2).mean() for p, t in zip(preds, targets))
    torch.testing.assert_close(loss, expected)
    assert set(parts) == {'p_loss', 'cos_loss', 'sin_loss', 'width_loss'}
