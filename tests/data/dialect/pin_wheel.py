params = Parameters()
params.add('hub_height', 10.0, min=5.0, max=20.0, semantic_type='hub_height')
params.add('hub_radius', 20.0, min=10.0, max=40.0, semantic_type='hub_radius')
params.add('pin_count', 6, min=3, max=12, semantic_type='pin_radial_count')
params.add('pin_length', 12.0, min=6.0, max=24.0, semantic_type='pin_length')
params.add('pin_offset', 24.0, min=12.0, max=48.0, expression='hub_radius * 1.2', semantic_type='pin_radial_offset')
params.add('pin_width', 4.0, min=2.0, max=8.0, semantic_type='pin_width')

part = Part('sample_0000107', category='pin_wheel', parameters=params, seed=107, sample_id='sample_0000107', units='mm')
cylinder = part.cylinder(name='hub', radius=params['hub_radius'], height=params['hub_height'], semantic_type='hub_body')
box = part.box(name='pin', length=params['pin_length'], width=params['pin_width'], height=params['hub_height'], semantic_type='radial_pin')
moved = part.translate(name='pin_place', target=box, offset=[params['pin_offset'], 0.0, 0.0], semantic_type='pin_placement')
pattern = part.circular_pattern(name='pin_ring', target=moved, count=params['pin_count'], semantic_type='pin_array')
join = part.boolean_join(name='wheel', target=cylinder, tool=pattern, semantic_type='wheel_union')

__all__ = ['part']
