"""The report page (experiments.report): what each section shows is said under its heading."""


def test_every_report_section_has_a_caption():
    from experiments.report import CAPTIONS, SECTIONS
    assert {key for key, _, _ in SECTIONS} == set(CAPTIONS)
