package sgmgrasp

import (
	"bytes"
	"errors"
	"math"
	"strings"
	"testing"
)

// smallConfig is a 320x240 camera with a 64-disparity SGM, fast enough for a unit test.
func smallConfig(t *testing.T) *Config {
	t.Helper()
	cfg, err := NewConfig()
	if err != nil {
		t.Fatalf("sgg_config_init: %v", err)
	}
	cfg.SetCamera(320, 240, 271.5, 159.5, 119.5)
	cfg.SetNumDisparities(64)
	return cfg
}

func TestVersionNumberMatchesHeader(t *testing.T) {
	if got := VersionNumber(); int(got)/10000 != VersionMajor {
		t.Fatalf("sgg_version_number() = %d, header major is %d", got, VersionMajor)
	}
}

func TestSameSeedGivesSameSampleAndLabels(t *testing.T) {
	cfg := smallConfig(t)
	if err := cfg.Validate(); err != nil {
		t.Fatalf("small config rejected: %v", err)
	}
	ctx, err := NewContext(cfg)
	if err != nil {
		t.Fatalf("sgg_ctx_new: %v", err)
	}
	defer ctx.Free()
	first, err := NewSample()
	if err != nil {
		t.Fatal(err)
	}
	defer first.Free()
	second, err := NewSample()
	if err != nil {
		t.Fatal(err)
	}
	defer second.Free()
	for _, s := range []*Sample{first, second} {
		if err := ctx.Generate(7, s); err != nil {
			t.Fatalf("sgg_ctx_generate(7): %v", err)
		}
	}

	leftA, err := first.Image(ImageLeft)
	if err != nil {
		t.Fatal(err)
	}
	leftB, err := second.Image(ImageLeft)
	if err != nil {
		t.Fatal(err)
	}
	if leftA.Width != 320 || leftA.Height != 240 || leftA.Format != FormatU8 {
		t.Fatalf("left image is %dx%d format %d, want 320x240 U8", leftA.Width, leftA.Height, leftA.Format)
	}
	if !bytes.Equal(leftA.Pixels, leftB.Pixels) {
		t.Fatal("seed 7 generated twice gives different left images")
	}
	if bytes.Count(leftA.Pixels, []byte{leftA.Pixels[0]}) == len(leftA.Pixels) {
		t.Fatal("left image is constant: nothing was rendered")
	}

	depth, err := first.Image(ImageDepth)
	if err != nil {
		t.Fatal(err)
	}
	if depth.Format != FormatF32 {
		t.Fatalf("depth format %d, want float32 (%d)", depth.Format, FormatF32)
	}
	valid := 0
	for _, z := range depth.Float32s() {
		if z > 0 && !math.IsInf(float64(z), 0) && !math.IsNaN(float64(z)) {
			if z > 3 {
				t.Fatalf("depth %g m is beyond any camera distance the config allows", z)
			}
			valid++
		}
	}
	if valid < depth.Width*depth.Height/10 {
		t.Fatalf("only %d of %d depth pixels are valid", valid, depth.Width*depth.Height)
	}

	grasps, err := first.Grasps()
	if err != nil {
		t.Fatal(err)
	}
	again, err := second.Grasps()
	if err != nil {
		t.Fatal(err)
	}
	if len(grasps) == 0 {
		t.Fatal("seed 7 has no grasps")
	}
	if len(grasps) != len(again) {
		t.Fatalf("grasp counts differ: %d vs %d", len(grasps), len(again))
	}
	for i, g := range grasps {
		if g != again[i] {
			t.Fatalf("grasp %d differs between the two generations: %+v vs %+v", i, g, again[i])
		}
		if g.CenterX < 0 || g.CenterX >= 320 || g.CenterY < 0 || g.CenterY >= 240 {
			t.Fatalf("grasp %d centre (%g, %g) outside the image", i, g.CenterX, g.CenterY)
		}
		if g.Angle < -math.Pi/2 || g.Angle >= math.Pi/2 || g.Opening <= 0 || g.Jaw <= 0 || g.Object < 1 {
			t.Fatalf("grasp %d breaks the documented ranges: %+v", i, g)
		}
	}
}

func TestOutOfRangeWidthIsEInvalNamingWidth(t *testing.T) {
	cfg := smallConfig(t)
	cfg.SetCamera(100000, 240, 271.5, 159.5, 119.5)
	ctx, err := NewContext(cfg)
	if ctx != nil || err == nil {
		ctx.Free()
		t.Fatal("sgg_ctx_new accepted width 100000")
	}
	var sggErr *Error
	if !errors.As(err, &sggErr) || sggErr.Status != StatusEInval {
		t.Fatalf("got %v, want SGG_EINVAL", err)
	}
	if !strings.Contains(sggErr.Message, "width") {
		t.Fatalf("message %q does not name width", sggErr.Message)
	}
	if err := cfg.Validate(); err == nil || !strings.Contains(err.Error(), "width") {
		t.Fatalf("sgg_config_validate: got %v, want an error naming width", err)
	}
}

func TestFreeIsIdempotentAndAcceptsNull(t *testing.T) {
	FreeNullHandles()
	sample, err := NewSample()
	if err != nil {
		t.Fatal(err)
	}
	sample.Free()
	sample.Free() // the wrapper nils the handle, so this is sgg_sample_free(NULL)
	ctx, err := NewContext(smallConfig(t))
	if err != nil {
		t.Fatal(err)
	}
	ctx.Free()
	ctx.Free()
}
