"""The report page (experiments.report): what each section shows is said under its heading."""


def test_every_report_section_has_a_caption():
    from experiments.report import CAPTIONS, SECTIONS
    assert {key for key, _, _ in SECTIONS} == set(CAPTIONS)


def test_the_time_to_error_table_lists_the_studies_that_measured_it(tmp_path):
    import json

    from experiments.report import _time_to_error
    t = {"model": "diffusion", "mean_rel_error": 0.11, "fast_path_first_frame_s": 0.5,
         "reference_seconds_to_error": 40.0, "reference_over_fast_path_first_frame": 80.0}
    for name, tte in (("timed", t), ("untimed", None)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "study.json").write_text(json.dumps({"time_to_error": tte, "timing": {"width": 180}}))
    page = _time_to_error(sorted(tmp_path.glob("*/study.json")))
    assert page.count("<tr>") == 2 and "<td>timed</td>" in page and "<td>80</td>" in page and "untimed" not in page
    assert _time_to_error([tmp_path / "untimed" / "study.json"]) == ""
