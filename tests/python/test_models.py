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
    result = model.compute_loss(x, targets)
    preds = [result['pred'][k] for k in ('pos', 'cos', 'sin', 'width')]
    expected = sum(((p - t) ** 2).mean() for p, t in zip(preds, targets))
    torch.testing.assert_close(result['loss'], expected)
    assert set(result['losses']) == {'p_loss', 'cos_loss', 'sin_loss', 'width_loss'}


class SeparateHeads(GGCNN):
    """GG-CNN's forward as written upstream: the four heads one by one."""
    def forward(self, x):
        for layer in (self.conv1, self.conv2, self.conv3, self.convt1, self.convt2, self.convt3):
            x = torch.relu(layer(x))
        return (self.pos_output(x), self.cos_output(x), self.sin_output(x), self.width_output(x))


def test_stacked_heads_compute_ggcnns_four_maps():
    torch.manual_seed(1)
    model = GGCNN()
    reference = SeparateHeads()
    reference.load_state_dict(model.state_dict())
    x = torch.randn(2, 1, 96, 96)
    for ours, theirs in zip(model(x), reference(x)):
        torch.testing.assert_close(ours, theirs, rtol=1e-5, atol=1e-5)


def _random_loss_inputs(seed):
    """A GG-CNN, a random 48 x 48 batch of two and targets with about 10 % labelled pixels."""
    torch.manual_seed(seed)
    model = GGCNN()
    x = torch.randn(2, 1, 48, 48)
    pos = (torch.rand(2, 1, 48, 48) > 0.9).float()
    targets = (pos,) + tuple(torch.rand(2, 1, 48, 48) for _ in range(3))
    return model, x, targets


class ZeroPredictions(GGCNN):
    """Predicts 0 everywhere, so that the loss is a function of the targets alone."""
    def forward(self, x):
        return tuple(torch.zeros_like(x) for _ in range(4))


def _maps(*rows):
    return torch.tensor(rows, dtype=torch.float32).view(1, 1, 2, 2)


def test_positive_weight_counts_a_labelled_pixel_w_times_by_hand():
    # 2 x 2 maps, one labelled pixel (top left), predictions 0: each term is the mean of
    # weight x target^2 with weight 10 on the labelled pixel and 1 elsewhere.
    targets = (_maps(1, 0, 0, 0), _maps(1, 1, 1, 1), _maps(0, 0, 0, 0), _maps(0.5, 0, 0, 0))
    x = torch.zeros(1, 1, 2, 2)
    weighted = ZeroPredictions().compute_loss(x, targets, positive_weight=10.0)['losses']
    assert {k: float(v) for k, v in weighted.items()} == \
        {'p_loss': 10 / 4, 'cos_loss': 13 / 4, 'sin_loss': 0.0, 'width_loss': 10 * 0.25 / 4}
    plain = ZeroPredictions().compute_loss(x, targets)
    assert float(plain['loss']) == 1 / 4 + 1 + 0 + 0.25 / 4    # GG-CNN's unweighted sum


def test_graded_quality_targets_keep_the_labelled_pixels_weight_by_hand():
    # A graded quality of 0.5 still marks a labelled pixel: weight 10, (0 - 0.5)^2 = 0.25.
    targets = (_maps(0.5, 0, 0, 0), _maps(1, 1, 1, 1), _maps(0, 0, 0, 0), _maps(0, 0, 0, 0))
    losses = ZeroPredictions().compute_loss(torch.zeros(1, 1, 2, 2), targets,
                                            positive_weight=10.0)['losses']
    assert float(losses['p_loss']) == 10 * 0.25 / 4 and float(losses['cos_loss']) == 13 / 4


def test_balance_crops_shares_the_extra_weight_by_hand():
    # Crop A has 1 labelled pixel, crop B 3; the batch mean is 2, so A's labelled pixel weighs
    # 1 + 9 x 2 / 1 = 19 and each of B's 1 + 9 x 2 / 3 = 7: p_loss = (19 + 3 x 7) / 8 = 5.
    pos = torch.tensor([[1, 0, 0, 0], [1, 1, 1, 0]], dtype=torch.float32).view(2, 1, 2, 2)
    zeros = torch.zeros_like(pos)
    losses = ZeroPredictions().compute_loss(torch.zeros(2, 1, 2, 2), (pos, zeros, zeros, zeros),
                                            positive_weight=10.0, balance_crops=True)['losses']
    assert float(losses['p_loss']) == 5.0


def test_width_weight_scales_the_width_term_only():
    model, x, targets = _random_loss_inputs(4)
    plain = model.compute_loss(x, targets, positive_weight=3.0)
    weighted = model.compute_loss(x, targets, positive_weight=3.0, width_weight=4.0)
    for name in ('p_loss', 'cos_loss', 'sin_loss'):
        torch.testing.assert_close(weighted['losses'][name], plain['losses'][name])
    width = plain['losses']['width_loss']
    torch.testing.assert_close(weighted['losses']['width_loss'], 4.0 * width)
    torch.testing.assert_close(weighted['loss'], plain['loss'] + 3.0 * width)


def test_balance_crops_gives_every_crops_labels_the_same_weight():
    torch.manual_seed(5)
    model = GGCNN()
    x = torch.randn(2, 1, 48, 48)
    pos = torch.zeros(2, 1, 48, 48)
    pos[0, 0, 5:25, 5:25] = 1.0      # 400 labelled pixels: a large object
    pos[1, 0, 30:35, 30:35] = 1.0    # 25: a small one
    targets = (pos,) + tuple(torch.rand(2, 1, 48, 48) for _ in range(3))
    result = model.compute_loss(x, targets, positive_weight=10.0, balance_crops=True)
    pred = result['pred']
    # each crop's labels share the batch mean count (212.5 pixels) of extra weight
    scale = torch.tensor([212.5 / 400, 212.5 / 25]).view(2, 1, 1, 1)
    weight = 1 + 9 * pos * scale
    for name, key, target in zip(('pos', 'cos', 'sin', 'width'),
                                 ('p_loss', 'cos_loss', 'sin_loss', 'width_loss'), targets):
        torch.testing.assert_close(result['losses'][key],
                                   (weight * (pred[name] - target) ** 2).mean())
    # equal label counts: the same as the per-pixel weighting
    even = pos.clone()
    even[1] = pos[0]
    targets = (even,) + targets[1:]
    torch.testing.assert_close(model.compute_loss(x, targets, 10.0, balance_crops=True)['loss'],
                               model.compute_loss(x, targets, 10.0)['loss'])


def test_load_ggcnn_rebuilds_any_recipes_filter_sizes_from_the_state_dict():
    """A checkpoint carries its shape: load_ggcnn gives back the same network, GG-CNN's or a
    wider recipe's, and the recipe's model() is GG-CNN's unless the recipe says otherwise."""
    from torch_data.models import FILTER_SIZES, load_ggcnn
    from torch_data.recipes import RECIPES
    paper = RECIPES['paper'].model()
    assert [m.out_channels for m in (paper.conv1, paper.conv2, paper.conv3, paper.convt1,
                                     paper.convt2, paper.convt3)] == list(FILTER_SIZES)
    assert count_parameters(paper) == 62420    # GG-CNN's own network
    wider = RECIPES['paper'].with_changes(filter_sizes=(32,) * 6).model()
    assert [m.out_channels for m in (wider.conv1, wider.conv2, wider.conv3, wider.convt1,
                                     wider.convt2, wider.convt3)] == [32] * 6
    x = torch.randn(1, 1, 48, 48)
    for sizes in (FILTER_SIZES, (32,) * 6, (64, 32, 16, 16, 32, 64)):
        torch.manual_seed(0)
        original = GGCNN(filter_sizes=sizes)
        loaded = load_ggcnn(original.state_dict())
        assert loaded.conv1.out_channels == sizes[0] and loaded.convt3.out_channels == sizes[5]
        for a, b in zip(original(x), loaded(x)):
            assert torch.equal(a, b)
