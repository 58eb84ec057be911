package main

import (
	"fmt"

	corev1 "k8s.io/api/core/v1"
	apivalidation "k8s.io/apimachinery/pkg/api/validation"
	"k8s.io/apimachinery/pkg/util/intstr"
	"k8s.io/apimachinery/pkg/util/sets"
	"k8s.io/apimachinery/pkg/util/validation"
	"k8s.io/apimachinery/pkg/util/validation/field"
)

// validatePodSpec follows core/validation.ValidatePodSpec in what a pod
// template here can get wrong: container and volume names, images, ports,
// probes, resources and mounts.
func validatePodSpec(spec *corev1.PodSpec, path *field.Path) field.ErrorList {
	var errs field.ErrorList
	volumes, volumeErrs := validateVolumes(spec.Volumes, path.Child("volumes"))
	errs = append(errs, volumeErrs...)
	if len(spec.Containers) == 0 {
		errs = append(errs, field.Required(path.Child("containers"), ""))
	}
	names := sets.New[string]()
	for i := range spec.Containers {
		c := &spec.Containers[i]
		cPath := path.Child("containers").Index(i)
		if names.Has(c.Name) {
			errs = append(errs, field.Duplicate(cPath.Child("name"), c.Name))
		}
		names.Insert(c.Name)
		errs = append(errs, validateContainer(c, volumes, cPath)...)
	}
	if spec.TerminationGracePeriodSeconds != nil {
		errs = append(errs, apivalidation.ValidateNonnegativeField(*spec.TerminationGracePeriodSeconds,
			path.Child("terminationGracePeriodSeconds"))...)
	}
	if sc := spec.SecurityContext; sc != nil {
		scPath := path.Child("securityContext")
		for name, id := range map[string]*int64{"runAsUser": sc.RunAsUser, "runAsGroup": sc.RunAsGroup, "fsGroup": sc.FSGroup} {
			if id != nil {
				for _, msg := range validation.IsValidUserID(*id) {
					errs = append(errs, field.Invalid(scPath.Child(name), *id, msg))
				}
			}
		}
		if sc.RunAsNonRoot != nil && *sc.RunAsNonRoot && sc.RunAsUser != nil && *sc.RunAsUser == 0 {
			errs = append(errs, field.Invalid(scPath.Child("runAsUser"), 0, "must be non-zero when runAsNonRoot is true"))
		}
	}
	return errs
}

func validateContainer(c *corev1.Container, volumes sets.Set[string], path *field.Path) field.ErrorList {
	var errs field.ErrorList
	if c.Name == "" {
		errs = append(errs, field.Required(path.Child("name"), ""))
	} else {
		for _, msg := range validation.IsDNS1123Label(c.Name) {
			errs = append(errs, field.Invalid(path.Child("name"), c.Name, msg))
		}
	}
	if c.Image == "" {
		errs = append(errs, field.Required(path.Child("image"), ""))
	}
	portNames := sets.New[string]()
	for i, port := range c.Ports {
		pPath := path.Child("ports").Index(i)
		if port.Name != "" {
			for _, msg := range validation.IsValidPortName(port.Name) {
				errs = append(errs, field.Invalid(pPath.Child("name"), port.Name, msg))
			}
			if portNames.Has(port.Name) {
				errs = append(errs, field.Duplicate(pPath.Child("name"), port.Name))
			}
			portNames.Insert(port.Name)
		}
		for _, msg := range validation.IsValidPortNum(int(port.ContainerPort)) {
			errs = append(errs, field.Invalid(pPath.Child("containerPort"), port.ContainerPort, msg))
		}
	}
	errs = append(errs, validateProbe(c.ReadinessProbe, false, c.Ports, path.Child("readinessProbe"))...)
	errs = append(errs, validateProbe(c.LivenessProbe, true, c.Ports, path.Child("livenessProbe"))...)
	errs = append(errs, validateProbe(c.StartupProbe, true, c.Ports, path.Child("startupProbe"))...)
	errs = append(errs, validateResources(&c.Resources, path.Child("resources"))...)
	for i, mount := range c.VolumeMounts {
		mPath := path.Child("volumeMounts").Index(i)
		if !volumes.Has(mount.Name) {
			errs = append(errs, field.NotFound(mPath.Child("name"), mount.Name))
		}
		if mount.MountPath == "" {
			errs = append(errs, field.Required(mPath.Child("mountPath"), ""))
		}
	}
	return errs
}

// validateProbe follows core/validation.validateProbe: exactly one handler,
// a port that exists, and successThreshold 1 where only 1 makes sense.
func validateProbe(probe *corev1.Probe, mustSucceedOnce bool, ports []corev1.ContainerPort, path *field.Path) field.ErrorList {
	if probe == nil {
		return nil
	}
	var errs field.ErrorList
	handlers := 0
	h := probe.ProbeHandler
	if h.Exec != nil {
		handlers++
	}
	if h.HTTPGet != nil {
		handlers++
		errs = append(errs, validatePortNumOrName(h.HTTPGet.Port, ports, path.Child("httpGet", "port"))...)
	}
	if h.TCPSocket != nil {
		handlers++
		errs = append(errs, validatePortNumOrName(h.TCPSocket.Port, ports, path.Child("tcpSocket", "port"))...)
	}
	if h.GRPC != nil {
		handlers++
		for _, msg := range validation.IsValidPortNum(int(h.GRPC.Port)) {
			errs = append(errs, field.Invalid(path.Child("grpc", "port"), h.GRPC.Port, msg))
		}
	}
	switch {
	case handlers == 0:
		errs = append(errs, field.Required(path, "must specify a handler type"))
	case handlers > 1:
		errs = append(errs, field.Forbidden(path, "may not specify more than 1 handler type"))
	}
	for name, value := range map[string]int32{"initialDelaySeconds": probe.InitialDelaySeconds, "timeoutSeconds": probe.TimeoutSeconds,
		"periodSeconds": probe.PeriodSeconds, "successThreshold": probe.SuccessThreshold, "failureThreshold": probe.FailureThreshold} {
		errs = append(errs, apivalidation.ValidateNonnegativeField(int64(value), path.Child(name))...)
	}
	if mustSucceedOnce && probe.SuccessThreshold > 1 {
		errs = append(errs, field.Invalid(path.Child("successThreshold"), probe.SuccessThreshold, "must be 1"))
	}
	return errs
}

// validatePortNumOrName: a number in range, or the name of a container port.
func validatePortNumOrName(port intstr.IntOrString, ports []corev1.ContainerPort, path *field.Path) field.ErrorList {
	if port.Type == intstr.Int {
		var errs field.ErrorList
		for _, msg := range validation.IsValidPortNum(port.IntValue()) {
			errs = append(errs, field.Invalid(path, port.IntValue(), msg))
		}
		return errs
	}
	for _, p := range ports {
		if p.Name == port.StrVal {
			return nil
		}
	}
	return field.ErrorList{field.Invalid(path, port.StrVal, "must be the name of a container port")}
}

// validateResources follows core/validation.ValidateContainerResourceRequirements:
// no negative quantities, and no request above its limit.
func validateResources(r *corev1.ResourceRequirements, path *field.Path) field.ErrorList {
	var errs field.ErrorList
	for name, quantity := range r.Limits {
		if quantity.Sign() < 0 {
			errs = append(errs, field.Invalid(path.Child("limits").Key(string(name)), quantity.String(), "must be greater than or equal to 0"))
		}
	}
	for name, quantity := range r.Requests {
		if quantity.Sign() < 0 {
			errs = append(errs, field.Invalid(path.Child("requests").Key(string(name)), quantity.String(), "must be greater than or equal to 0"))
		}
		if limit, ok := r.Limits[name]; ok && quantity.Cmp(limit) > 0 {
			errs = append(errs, field.Invalid(path.Child("requests").Key(string(name)), quantity.String(),
				fmt.Sprintf("must be less than or equal to %s limit of %s", name, limit.String())))
		}
	}
	return errs
}

// validateVolumes: unique DNS-label names, exactly one source each, and a
// claim name for persistentVolumeClaim. Returns the names for the mounts.
func validateVolumes(volumes []corev1.Volume, path *field.Path) (sets.Set[string], field.ErrorList) {
	var errs field.ErrorList
	names := sets.New[string]()
	for i, v := range volumes {
		vPath := path.Index(i)
		for _, msg := range validation.IsDNS1123Label(v.Name) {
			errs = append(errs, field.Invalid(vPath.Child("name"), v.Name, msg))
		}
		if names.Has(v.Name) {
			errs = append(errs, field.Duplicate(vPath.Child("name"), v.Name))
		}
		names.Insert(v.Name)
		sources := 0
		for _, set := range []bool{v.PersistentVolumeClaim != nil, v.EmptyDir != nil, v.ConfigMap != nil,
			v.Secret != nil, v.HostPath != nil, v.Projected != nil, v.DownwardAPI != nil, v.Ephemeral != nil,
			v.CSI != nil, v.NFS != nil, v.Image != nil} {
			if set {
				sources++
			}
		}
		if sources != 1 {
			errs = append(errs, field.Invalid(vPath, v.Name, fmt.Sprintf("must specify exactly 1 volume source, not %d", sources)))
		}
		if pvc := v.PersistentVolumeClaim; pvc != nil && pvc.ClaimName == "" {
			errs = append(errs, field.Required(vPath.Child("persistentVolumeClaim", "claimName"), ""))
		}
	}
	return names, errs
}
