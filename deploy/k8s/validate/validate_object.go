package main

import (
	appsv1 "k8s.io/api/apps/v1"
	batchv1 "k8s.io/api/batch/v1"
	corev1 "k8s.io/api/core/v1"
	policyv1 "k8s.io/api/policy/v1"
	"k8s.io/apimachinery/pkg/api/meta"
	apivalidation "k8s.io/apimachinery/pkg/api/validation"
	metav1 "k8s.io/apimachinery/pkg/apis/meta/v1"
	"k8s.io/apimachinery/pkg/runtime"
	"k8s.io/apimachinery/pkg/util/validation/field"
)

// validateObject runs the API's validation that works without a cluster on
// a decoded object.
//
// Kubernetes' own validators of the built-in kinds (pkg/apis/*/validation)
// live in the k8s.io/kubernetes module, which cannot be required as a
// library (its go.mod names the k8s.io staging modules at v0.0.0). What the
// published modules offer is used as is: apimachinery's ObjectMeta, name,
// label, label-selector, port and quantity validation. On top of it, the
// validate_*.go files restate the subset of the built-in kinds' rules that a
// wrong manifest here would break (with the API server's messages and field
// paths), each marked with the Kubernetes function it follows.
func validateObject(obj runtime.Object) field.ErrorList {
	var errs field.ErrorList
	if accessor, err := meta.Accessor(obj); err == nil {
		// Every kind registered here is namespaced; the API server takes an
		// unset namespace from the request (kubectl's current one).
		if accessor.GetNamespace() == "" {
			accessor.SetNamespace(metav1.NamespaceDefault)
		}
		errs = append(errs, apivalidation.ValidateObjectMetaAccessor(accessor, true,
			nameRuleOf(obj), field.NewPath("metadata"))...)
	}
	spec := field.NewPath("spec")
	switch o := obj.(type) {
	case *appsv1.Deployment:
		errs = append(errs, validateDeploymentSpec(&o.Spec, spec)...)
	case *batchv1.Job:
		errs = append(errs, validateJobSpec(&o.Spec, spec)...)
	case *corev1.Service:
		errs = append(errs, validateServiceSpec(&o.Spec, spec)...)
	case *corev1.PersistentVolumeClaim:
		errs = append(errs, validatePersistentVolumeClaimSpec(&o.Spec, spec)...)
	case *policyv1.PodDisruptionBudget:
		errs = append(errs, validatePodDisruptionBudgetSpec(&o.Spec, spec)...)
	case *corev1.Pod:
		errs = append(errs, validatePodSpec(&o.Spec, spec)...)
	}
	return errs
}

// nameRuleOf is the name format of each kind (Kubernetes' ValidateXName):
// Services are DNS-1035 labels, the others here DNS-1123 subdomains.
func nameRuleOf(obj runtime.Object) apivalidation.ValidateNameFunc {
	if _, isService := obj.(*corev1.Service); isService {
		return apivalidation.NameIsDNS1035Label
	}
	return apivalidation.NameIsDNSSubdomain
}
