<?xml version="1.0" encoding="utf-8"?>
<!--
  Scene 'tiny' (scene hash 0c7ad00cca4dd39f) of the lightning testbed, exported for Mitsuba 3
  by groundtruth.mitsuba_xml.export_xml: stock plugins only, the cloud as .vol grids beside this file.
  Units: km, km^-1, point intensities W sr^-1; the image is radiance W km^-2 sr^-1 at 675/520/460 nm
  stored as R/G/B: render with an *_rgb variant, e.g.
      mitsuba -m scalar_rgb -Dspp=1024 scene.xml
  Integrator: volpath, single scattering (max_depth 2).
  Approximated (the testbed reference's per-channel mixturephase has no stock equivalent):
    * air phase: the Rayleigh share of air scattering per channel, w_R = (0.02219, 0.04814, 0.06891) at 675/520/460 nm, is written as its channel mean 0.04642 (blendphase of hg g = 0.7 and rayleigh takes one scalar weight)
    * cloud box phase: the cloud's share of scattering w_c(x, λ) = σ_s,cloud / (σ_s,cloud + σ_s,air) per channel is written as its channel mean, a one-channel grid cloud_weight.vol (largest channel spread 0.108), in a blendphase of the air phase and hg g = 0.85
  Everything else is exact. The image difference this makes is measured in
  docs/mitsuba-export.md of the testbed.
-->
<scene version="3.0.0">
    <default name="spp" value="16" />
    <default name="resx" value="32" />
    <default name="resy" value="24" />
    <default name="max_depth" value="2" />
    <default name="seed" value="0" />
    <integrator type="volpath">
        <integer name="max_depth" value="$max_depth" />
    </integrator>
    <medium type="homogeneous" id="air">
        <rgb name="sigma_t" value="0.651973268103188, 0.8671210719502846, 1.0" />
        <float name="scale" value="0.382589581858273" />
        <rgb name="albedo" value="0.9020019932719996, 0.9043537999189172, 0.9062453163435096" />
        <phase type="blendphase">
            <float name="weight" value="0.046417283948928446" />
            <phase type="hg" name="phase_0">
                <float name="g" value="0.7" />
            </phase>
            <phase type="rayleigh" name="phase_1" />
        </phase>
    </medium>
    <medium type="heterogeneous" id="cloudmedium">
        <volume type="gridvolume" name="sigma_t">
            <string name="filename" value="sigma_t.vol" />
            <transform name="to_world">
                <scale value="4.75, 4.75, 4.75" />
                <translate value="-2.375, -2.375, 1.125" />
            </transform>
        </volume>
        <volume type="gridvolume" name="albedo">
            <string name="filename" value="albedo.vol" />
            <transform name="to_world">
                <scale value="4.75, 4.75, 4.75" />
                <translate value="-2.375, -2.375, 1.125" />
            </transform>
        </volume>
        <float name="scale" value="1.0" />
        <phase type="blendphase">
            <volume type="gridvolume" name="weight">
                <string name="filename" value="cloud_weight.vol" />
                <transform name="to_world">
                    <scale value="4.75, 4.75, 4.75" />
                    <translate value="-2.375, -2.375, 1.125" />
                </transform>
            </volume>
            <phase type="blendphase" name="phase_0">
                <float name="weight" value="0.046417283948928446" />
                <phase type="hg" name="phase_0">
                    <float name="g" value="0.7" />
                </phase>
                <phase type="rayleigh" name="phase_1" />
            </phase>
            <phase type="hg" name="phase_1">
                <float name="g" value="0.85" />
            </phase>
        </phase>
    </medium>
    <shape type="cube" id="cloudbox">
        <transform name="to_world">
            <scale value="2.375, 2.375, 2.375" />
            <translate value="0.0, 0.0, 3.5" />
        </transform>
        <bsdf type="null" />
        <ref name="interior" id="cloudmedium" />
        <ref name="exterior" id="air" />
    </shape>
    <sensor type="perspective" id="camera">
        <float name="fov" value="45.0" />
        <string name="fov_axis" value="y" />
        <float name="near_clip" value="1e-06" />
        <float name="far_clip" value="10000000.0" />
        <transform name="to_world">
            <lookat origin="0.0, -8.0, 0.8" target="0.0, 0.0, 2.4" up="0.0, 0.0, 1.0" />
        </transform>
        <ref name="medium" id="air" />
        <film type="hdrfilm">
            <integer name="width" value="$resx" />
            <integer name="height" value="$resy" />
            <string name="pixel_format" value="rgb" />
            <string name="component_format" value="float32" />
            <rfilter type="box" />
        </film>
        <sampler type="independent">
            <integer name="sample_count" value="$spp" />
            <integer name="seed" value="$seed" />
        </sampler>
    </sensor>
    <emitter type="point" id="light00000">
        <point name="position" value="0.17931396445989542, -0.026887813612224157, 2.077270854384748" />
        <rgb name="intensity" value="2.5466299119159044, 2.546629911915905, 2.5466299119159044" />
    </emitter>
    <emitter type="point" id="light00001">
        <point name="position" value="0.20006167073334938, -0.09421559407065679, 1.836543929307153" />
        <rgb name="intensity" value="2.5466299119159044, 2.546629911915905, 2.5466299119159044" />
    </emitter>
    <emitter type="point" id="light00002">
        <point name="position" value="0.2862073986104403, -0.1461327459949831, 1.604231134907442" />
        <rgb name="intensity" value="2.5466299119159044, 2.546629911915905, 2.5466299119159044" />
    </emitter>
    <emitter type="point" id="light00003">
        <point name="position" value="0.3072885168553951, -0.1824091290115805, 1.3541217695596215" />
        <rgb name="intensity" value="2.5466299119159044, 2.546629911915905, 2.5466299119159044" />
    </emitter>
    <emitter type="point" id="light00004">
        <point name="position" value="0.3238793303812253, -0.17809247987747445, 1.100087877557379" />
        <rgb name="intensity" value="2.5466299119159044, 2.546629911915905, 2.5466299119159044" />
    </emitter>
    <emitter type="point" id="light00005">
        <point name="position" value="0.35347521985243946, -0.1798563363317809, 0.8471566394323415" />
        <rgb name="intensity" value="2.5466299119159044, 2.546629911915905, 2.5466299119159044" />
    </emitter>
    <emitter type="point" id="light00006">
        <point name="position" value="0.39173408403743826, -0.26329192569628396, 0.6164361874828082" />
        <rgb name="intensity" value="2.5466299119159044, 2.546629911915905, 2.5466299119159044" />
    </emitter>
    <emitter type="point" id="light00007">
        <point name="position" value="0.4891843882968816, -0.38003406301801845, 0.41371968383214536" />
        <rgb name="intensity" value="2.5466299119159044, 2.546629911915905, 2.5466299119159044" />
    </emitter>
    <emitter type="point" id="light00008">
        <point name="position" value="0.569869030196842, -0.36707509602179533, 0.18286872152701883" />
        <rgb name="intensity" value="2.5466299119159044, 2.546629911915905, 2.5466299119159044" />
    </emitter>
    <emitter type="point" id="light00009">
        <point name="position" value="0.45569567265540617, -0.3283780804951355, 0.447252286474203" />
        <rgb name="intensity" value="1.2733149559579522, 1.2733149559579524, 1.2733149559579522" />
    </emitter>
</scene>
